//! `kit::GroupLayout::group` keeps the bind groups it makes: the same resources give the same
//! group, other resources another, and no more than its bound are kept.
use lightprop_gpu::{AdapterChoice, GpuContext};
use lightprop_kit::{Bind, texture_layout};

fn texture(device: &wgpu::Device) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: None,
            size: wgpu::Extent3d {
                width: 4,
                height: 4,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba16Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

#[test]
fn a_layout_reuses_the_group_of_the_same_resources() {
    let gpu = match GpuContext::new(&AdapterChoice::Auto) {
        Ok(g) => g,
        Err(e) => {
            eprintln!("SKIPPED: no adapter ({e})");
            return;
        }
    };
    let device = &gpu.device;
    let layout = texture_layout(device, "test", 2, false);
    let (a, b) = (texture(device), texture(device));
    let ab = layout.group(device, "ab", &[Bind::View(&a), Bind::View(&b)]);
    let again = layout.group(device, "ab", &[Bind::View(&a), Bind::View(&b)]);
    assert_eq!(ab, again, "the same views must give the kept group");
    let ba = layout.group(device, "ba", &[Bind::View(&b), Bind::View(&a)]);
    assert_ne!(ab, ba, "views in other bindings must give another group");
    // A view of the same texture is another resource: it gets its own group.
    let a2 = a.texture().create_view(&Default::default());
    let a2b = layout.group(device, "a2b", &[Bind::View(&a2), Bind::View(&b)]);
    assert_ne!(ab, a2b);
    assert_eq!(layout.kept_groups(), 3);
    // Past its bound the oldest goes: many distinct sets never grow the cache without end.
    let views: Vec<_> = (0..40).map(|_| texture(device)).collect();
    for v in &views {
        layout.group(device, "many", &[Bind::View(v), Bind::View(&b)]);
    }
    assert_eq!(layout.kept_groups(), 16);
    let fresh = layout.group(device, "ab", &[Bind::View(&a), Bind::View(&b)]);
    assert_ne!(
        ab, fresh,
        "the oldest group was dropped, so it is made again"
    );
}

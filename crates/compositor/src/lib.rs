//! Compositing passes of the slice loop and the frame's end.
//!
//! - [`LightSeed`] (frame): fills the light buffer with full transmittance before slice 0.
//! - [`EyeComposite`] (per slice): composites slab k into the eye buffer with opacity
//!   correction and in-scattering `a * alpha * (p * E * T + ambient)`.
//! - [`LightAttenuate`] (per slice): `T_next = T * exp(-sigma_t * D / |l.s|)` per light ray.
//! - [`SurfaceShade`] (frame, mixed scenes): shades region-1 and region-3 surfaces in one
//!   step after the slices and writes `eye_surfaces`.
//! - [`LightSum`] (frame, in a `LightLoop`): adds each light sweep's eye buffer, weighted,
//!   into the loop's sum.
//! - [`Resolve`] (frame): background, exposure, tonemap; writes `output` (sRGB8) and `hdr`.
//!
//! No pass has a flag for a feature: with a `PolygonPrepass` in the pipeline (the `polygons`
//! and `polygon_shadows` features of `lightprop_slicing::features`) EyeComposite, LightSeed
//! and LightAttenuate also read its G-buffer and light-depth map and draw semi-transparent
//! triangles clipped to each slice's interval (paper section 4.1, region 2); with a
//! `Scattering` or `SoftShadows` node the eye and surface passes shade with the model.

mod common;
mod eye;
mod light;
mod light_sum;
mod resolve;
mod surface;

pub use eye::{EyeComposite, EyeCompositeParams, OpaqueStop, skip_layout_entries};
pub use light::{LightAttenuate, LightAttenuateParams, LightSeed, LightSeedParams};
pub use light_sum::{LightSum, LightSumParams};
pub use resolve::{Resolve, ResolveParams};
pub use surface::{SurfaceShade, SurfaceShadeParams};

/// WGSL files this crate owns, for [`lightprop_gpu::ShaderLibrary`].
pub const SHADERS: &[(&str, &str)] = &[
    (
        "compositor/eye_composite.wgsl",
        include_str!("../../../shaders/compositor/eye_composite.wgsl"),
    ),
    (
        "compositor/light_attenuate.wgsl",
        include_str!("../../../shaders/compositor/light_attenuate.wgsl"),
    ),
    (
        "compositor/resolve.wgsl",
        include_str!("../../../shaders/compositor/resolve.wgsl"),
    ),
    (
        "compositor/light_seed.wgsl",
        include_str!("../../../shaders/compositor/light_seed.wgsl"),
    ),
    (
        "compositor/eye_skip.wgsl",
        include_str!("../../../shaders/compositor/eye_skip.wgsl"),
    ),
    (
        "compositor/eye_stop.wgsl",
        include_str!("../../../shaders/compositor/eye_stop.wgsl"),
    ),
    (
        "compositor/eye_mixed.wgsl",
        include_str!("../../../shaders/compositor/eye_mixed.wgsl"),
    ),
    (
        "compositor/light_sum.wgsl",
        include_str!("../../../shaders/compositor/light_sum.wgsl"),
    ),
    (
        "compositor/surface_shade.wgsl",
        include_str!("../../../shaders/compositor/surface_shade.wgsl"),
    ),
];

/// The shader library the compositor's passes compile from.
pub fn shader_library() -> lightprop_gpu::ShaderLibrary {
    common::library()
}

/// Adds this crate's passes to `registry`.
pub fn register(registry: &mut lightprop_frame_graph::PassRegistry) {
    registry
        .add::<LightSeed>()
        .add::<EyeComposite>()
        .add::<LightAttenuate>()
        .add::<SurfaceShade>()
        .add::<LightSum>()
        .add::<Resolve>();
}

//! Execution on a real adapter (lavapipe in CI): a per-slice pass adds 1.0 to a carried
//! Rgba16Float texture (reading the state, writing the next) for N slices; the result must be N.
//! (Rgba16Float rather than R32Float: GL adapters cannot render to R32Float.)

use lightprop_frame_graph::{
    External, ExternalLayouts, Externals, FrameData, GraphError, PassErrorKind, PreparedGraph,
    SliceCount, TimingSource,
};

use crate::mock::{Budget, Plan, compile_text, compile_text_keeping};

const PIPELINE: &str = r#"
Pipeline(
    name: "add one per slice",
    buffers: {"light": (size: (4, 4), format: Rgba16Float), "eye": (format: Rgba16Float)},
    frame: [
        Node(name: "resolve", pass: Resolve()),
        Node(name: "slices", pass: SliceLoop(
            carry: {"light_buffer": "light_next"},
            per_slice: [
                Node(name: "eye", pass: Accum()),
                Node(name: "add", pass: AddOne(), bind: {"light_out": "light_next"}),
            ],
        )),
        Node(name: "seed", pass: Seed()),
    ],
)
"#;

fn assert_mentions(error: &GraphError, parts: &[&str]) {
    let message = error.to_string();
    for part in parts {
        assert!(
            message.contains(part),
            "message should mention `{part}`:\n{message}"
        );
    }
}

/// A device on the first adapter, with timestamp queries when `timestamps` and available;
/// `None` when the run asked to skip GPU tests.
fn device(timestamps: bool) -> Option<(wgpu::Device, wgpu::Queue)> {
    let skip = std::env::var("LIGHTPROP_SKIP_GPU_TESTS").as_deref() == Ok("1");
    if skip {
        eprintln!("skipping GPU test: LIGHTPROP_SKIP_GPU_TESTS=1");
        return None;
    }
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let options = wgpu::RequestAdapterOptions::default();
    let adapter = match pollster::block_on(instance.request_adapter(&options)) {
        Ok(adapter) => adapter,
        Err(error) => panic!(
            "no GPU adapter found ({error}); install a software one with \
             `apt-get install mesa-vulkan-drivers` (lavapipe), or set LIGHTPROP_SKIP_GPU_TESTS=1 \
             to skip GPU tests"
        ),
    };
    let features = match timestamps {
        true => adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
        false => wgpu::Features::empty(),
    };
    let info = adapter.get_info();
    eprintln!(
        "adapter: {} ({:?}), timestamps requested: {timestamps}",
        info.name, info.backend
    );
    let descriptor = wgpu::DeviceDescriptor {
        required_features: features,
        ..Default::default()
    };
    Some(pollster::block_on(adapter.request_device(&descriptor)).expect("device"))
}

fn f16_to_f32(bits: u16) -> f32 {
    let sign = if bits & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exponent = i32::from((bits >> 10) & 0x1f);
    let fraction = f32::from(bits & 0x3ff);
    match exponent {
        0 => sign * fraction * 2f32.powi(-24),
        31 => f32::NAN,
        e => sign * (1.0 + fraction / 1024.0) * 2f32.powi(e - 15),
    }
}

/// The first channel of texel (0, 0) of an R32Float or Rgba16Float texture.
fn read_texel(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> f32 {
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: 256,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(256),
                rows_per_image: None,
            },
        },
        wgpu::Extent3d {
            width: 1,
            height: 1,
            depth_or_array_layers: 1,
        },
    );
    queue.submit([encoder.finish()]);
    buffer.map_async(wgpu::MapMode::Read, .., |result| result.expect("map"));
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("poll");
    let bytes = buffer.get_mapped_range(..).expect("mapped").to_vec();
    match texture.format() {
        wgpu::TextureFormat::R32Float => {
            f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]])
        }
        wgpu::TextureFormat::Rgba16Float => f16_to_f32(u16::from_le_bytes([bytes[0], bytes[1]])),
        other => panic!("unexpected format {other:?}"),
    }
}

/// The `scene` external: its bind group layout, and externals holding a uniform buffer whose
/// offset is 100 in every channel.
fn scene(device: &wgpu::Device, queue: &wgpu::Queue) -> (ExternalLayouts, Externals) {
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("scene"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    });
    let uniform = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("scene"),
        size: 16,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    queue.write_buffer(&uniform, 0, bytemuck::cast_slice(&[100.0f32; 4]));
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("scene"),
        layout: &layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: uniform.as_entire_binding(),
        }],
    });
    let mut layouts = ExternalLayouts::new();
    layouts.insert("scene", layout);
    let mut externals = Externals::new();
    externals.insert("scene", External::bind_group(group));
    (layouts, externals)
}

/// The first channel of texel (0, 0) of the final value of `name`.
fn value(device: &wgpu::Device, queue: &wgpu::Queue, prepared: &PreparedGraph, name: &str) -> f32 {
    let texture = prepared
        .texture(name)
        .unwrap_or_else(|| panic!("no texture {name}"));
    read_texel(device, queue, texture)
}

#[test]
fn slices_add_up_through_ping_pong_and_every_node_is_timed() {
    for timestamps in [true, false] {
        let Some((device, queue)) = device(timestamps) else {
            return;
        };
        let graph = compile_text(PIPELINE, &[]).expect("compiles");
        match graph.prepare(&device, &queue, &ExternalLayouts::new()) {
            Err(
                e @ GraphError::Prepare {
                    failure: PassErrorKind::Binding,
                    ..
                },
            ) => assert_mentions(&e, &["test.ron:6:", "`resolve`", "`scene`"]),
            other => panic!(
                "expected a Prepare error without the scene layout, got {:?}",
                other.err()
            ),
        }
        let broken = PIPELINE.replace(
            "        Node(name: \"seed\", pass: Seed()),",
            "        Node(name: \"seed\", pass: Seed()),\n        Node(name: \"broken\", pass: BadShader()),",
        );
        let (layouts, externals) = scene(&device, &queue);
        let graph = compile_text(&broken, &[]).expect("compiles");
        match graph.prepare(&device, &queue, &layouts) {
            Err(e @ GraphError::Device { .. }) => {
                assert_mentions(&e, &["test.ron:15:", "`broken`"])
            }
            other => panic!(
                "expected a Device error from the broken shader, got {:?}",
                other.err()
            ),
        }

        let graph = compile_text(PIPELINE, &[]).expect("compiles");
        let mut prepared = graph.prepare(&device, &queue, &layouts).expect("prepares");

        let mut data = FrameData::new();
        data.insert(SliceCount(3));
        match prepared.execute(&device, &queue, &mut data, &Externals::new()) {
            Err(e @ GraphError::MissingExternal { .. }) => {
                assert_mentions(&e, &["test.ron:6:", "`scene`", "resolve"]);
            }
            other => panic!("expected MissingExternal, got {other:?}"),
        }
        match prepared.execute(&device, &queue, &mut FrameData::new(), &externals) {
            Err(
                e @ GraphError::Pass {
                    failure: PassErrorKind::MissingDatum,
                    ..
                },
            ) => assert_mentions(&e, &["test.ron:7:", "`slices`", "no SliceCount"]),
            other => panic!("expected a missing SliceCount error, got {other:?}"),
        }

        // 70 slices cross the 64-slice submit boundary; 5 ends on the other ping-pong texture.
        for slices in [70u32, 5] {
            data.insert(SliceCount(slices));
            let report = prepared
                .execute(&device, &queue, &mut data, &externals)
                .expect("executes");
            let n = slices as f32;
            let value = |name: &str| value(&device, &queue, &prepared, name);
            assert_eq!(value("light_next"), n, "final state after {slices} slices");
            assert_eq!(
                value("light_buffer"),
                n,
                "a carried state reads back as its final value"
            );
            assert_eq!(
                value("output"),
                n + 100.0,
                "resolve adds the external's offset"
            );
            assert_eq!(
                value("eye_buffer"),
                0.5 + n,
                "accumulated onto the clear colour 0.5"
            );

            let expected = if device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
                TimingSource::Gpu
            } else {
                TimingSource::WallClock
            };
            assert_eq!(report.timing_source, expected);
            let calls: Vec<(&str, u32)> = report
                .timings
                .iter()
                .map(|t| (t.node.as_str(), t.invocations))
                .collect();
            let mut sorted = calls.clone();
            sorted.sort();
            assert_eq!(
                sorted,
                [
                    ("add", slices),
                    ("eye", slices),
                    ("resolve", 1),
                    ("seed", 1)
                ]
            );
            assert_eq!(
                calls.first().map(|c| c.0),
                Some("seed"),
                "timings are in execution order"
            );
            assert!(
                report
                    .timings
                    .iter()
                    .all(|t| t.gpu_ms >= 0.0 && t.gpu_ms.is_finite())
            );
            assert!(report.update_ms >= 0.0 && report.update_ms.is_finite());
            assert!(report.frame_ms >= report.update_ms + report.record_ms);
            assert_eq!(report.memory_bytes, prepared.graph().memory_bytes());
            eprintln!("{report}");
        }
    }
}

/// The slice count comes from the frame data that `update` produces: `planner` reads the
/// caller's `Budget` and produces a `Plan`, `count` (listed first) turns it into the
/// `SliceCount`; `bump` modifies the resolved output in place (listed before its writer).
const PLANNED: &str = r#"
Pipeline(
    name: "planned slices",
    buffers: {"light": (size: (4, 4))},
    frame: [
        Node(name: "bump", pass: Bump()),
        Node(name: "count", pass: Count()),
        Node(name: "resolve", pass: Resolve()),
        Node(name: "slices", pass: SliceLoop(
            carry: {"light_buffer": "light_next"},
            per_slice: [
                Node(name: "eye", pass: Accum()),
                Node(name: "add", pass: AddOne()),
            ],
        )),
        Node(name: "planner", pass: Planner()),
        Node(name: "seed", pass: Seed()),
    ],
)
"#;

#[test]
fn update_produces_the_slice_count_and_inputs_must_be_supplied() {
    let Some((device, queue)) = device(false) else {
        return;
    };
    // Kept alive: otherwise bump's output may reuse the textures of the loop's results.
    let graph =
        compile_text_keeping(PLANNED, &[], &["light_next", "eye_buffer"]).expect("compiles");
    let order = graph.frame_order();
    let at = |name: &str| order.iter().position(|n| *n == name).expect(name);
    assert!(at("planner") < at("count"), "{order:?}");
    assert!(at("resolve") < at("bump"), "{order:?}");
    let (layouts, externals) = scene(&device, &queue);
    let mut prepared = graph.prepare(&device, &queue, &layouts).expect("prepares");

    let mut data = FrameData::new();
    match prepared.execute(&device, &queue, &mut data, &externals) {
        Err(e @ GraphError::MissingInput { .. }) => {
            assert_mentions(
                &e,
                &["test.ron:16:", "`budget`", "Budget", "planner", "insert it"],
            );
        }
        other => panic!("expected MissingInput, got {other:?}"),
    }
    assert!(data.get::<Plan>().is_none(), "nothing ran");

    // The frame data lives across frames: a new budget changes the next frame's slices.
    for slices in [7u32, 2] {
        data.insert(Budget(slices));
        let report = prepared
            .execute(&device, &queue, &mut data, &externals)
            .expect("executes");
        assert_eq!(data.get::<Plan>(), Some(&Plan(slices)), "planner's product");
        assert_eq!(data.get::<SliceCount>(), Some(&SliceCount(slices)));
        let n = slices as f32;
        let value = |name: &str| value(&device, &queue, &prepared, name);
        assert_eq!(value("light_next"), n, "AddOne ran once per planned slice");
        assert_eq!(value("eye_buffer"), 0.5 + n);
        assert_eq!(
            value("output"),
            n + 101.0,
            "resolve, then bump's +1 in place"
        );
        assert!(
            prepared.graph().resource("output~0").is_some(),
            "the unmodified version is its own resource"
        );
        let add = report
            .timings
            .iter()
            .find(|t| t.node == "add")
            .expect("add");
        assert_eq!(add.invocations, slices);
        assert!(report.update_ms >= 0.0 && report.update_ms <= report.frame_ms);
    }
}

/// Sweeps 2, 3 (split a quarter / three quarters, the second run one slice more) and 5 slices,
/// each seeding its carried state; the sum is read after the loop.
const LIGHTS: &str = r#"
Pipeline(
    name: "sum of light sweeps",
    buffers: {"light": (size: (4, 4), format: Rgba16Float), "eye": (format: Rgba16Float)},
    frame: [
        Node(name: "resolve", pass: Resolve(), bind: {"light_next": "total"}),
        Node(name: "lights", pass: LightLoop(
            per_light: [
                Node(name: "seed", pass: Seed()),
                Node(name: "planner", pass: Planner()),
                Node(name: "count", pass: Count()),
                Node(name: "slices", pass: SliceLoop(
                    carry: {"light_buffer": "light_next"},
                    per_slice: [
                        Node(name: "eye", pass: Accum()),
                        Node(name: "add", pass: AddOne(), bind: {"light_out": "light_next"}),
                    ],
                )),
                Node(name: "split", pass: Split()),
                Node(name: "sum", pass: WeightedSum()),
            ],
        )),
    ],
)
"#;

#[test]
fn a_light_loop_sums_its_sweeps_with_a_split_sweep_weighted() {
    use crate::mock::Budgets;
    use lightprop_frame_graph::Sweeps;
    use std::sync::Arc;
    for timestamps in [true, false] {
        let Some((device, queue)) = device(timestamps) else {
            return;
        };
        let (layouts, externals) = scene(&device, &queue);
        let graph = compile_text(LIGHTS, &[]).expect("compiles");
        let lights = graph.light_loop().expect("a light loop");
        let order: Vec<&str> = graph.nodes().iter().map(|n| n.name.as_str()).collect();
        let at = |name: &str| order.iter().position(|n| *n == name).unwrap();
        assert!(
            at("resolve") > lights.steps.last && at("seed") >= lights.steps.first,
            "the loop's nodes run together, resolve after them: {order:?}"
        );
        // Seeded before the loop, the carried state would reach sweep 2 used up: refused.
        let outside = LIGHTS
            .replace("                Node(name: \"seed\", pass: Seed()),\n", "")
            .replace(
                "        Node(name: \"lights\"",
                "        Node(name: \"seed\", pass: Seed()),\n        Node(name: \"lights\"",
            );
        match compile_text(&outside, &[]) {
            Err(e @ GraphError::WrongScope { .. }) => {
                assert_mentions(&e, &["`seed`", "light_buffer", "per_light"])
            }
            other => panic!("expected a WrongScope error, got {:?}", other.err()),
        }
        // Accumulated inside and read after: summed over the sweeps (the per-slice eye
        // buffer too, which resolve reads).
        assert_eq!(
            lights
                .sums
                .iter()
                .map(|&r| graph.resources()[r].name.as_str())
                .collect::<Vec<_>>(),
            ["eye_buffer", "total"]
        );
        let mut prepared = graph.prepare(&device, &queue, &layouts).expect("prepares");
        let mut data = FrameData::new();
        match prepared.execute(&device, &queue, &mut data, &externals) {
            Err(
                e @ GraphError::Pass {
                    failure: PassErrorKind::MissingDatum,
                    ..
                },
            ) => assert_mentions(&e, &["`lights`", "no Sweeps"]),
            other => panic!("expected a missing Sweeps error, got {other:?}"),
        }
        data.insert(Sweeps(Arc::new(Budgets(vec![2, 3, 5]))));
        // Twice: the sum is cleared once per frame, not carried into the next.
        for _ in 0..2 {
            let report = prepared
                .execute(&device, &queue, &mut data, &externals)
                .expect("executes");
            let runs: Vec<(usize, bool, f32, u32)> = report
                .sweeps
                .iter()
                .map(|s| (s.sweep, s.second, s.weight, s.slices))
                .collect();
            assert_eq!(
                runs,
                [
                    (0, false, 1.0, 2),
                    (1, false, 0.25, 3),
                    (1, true, 0.75, 4),
                    (2, false, 1.0, 5)
                ]
            );
            let total = 2.0 + 0.25 * 3.0 + 0.75 * 4.0 + 5.0;
            assert_eq!(value(&device, &queue, &prepared, "total"), total);
            assert_eq!(
                value(&device, &queue, &prepared, "output"),
                total + 100.0,
                "resolve runs once, after the loop, on the sum"
            );
            let calls = |name: &str| {
                report
                    .timings
                    .iter()
                    .find(|t| t.node == name)
                    .map_or(0, |t| t.invocations)
            };
            assert_eq!(
                (calls("seed"), calls("sum"), calls("add"), calls("resolve")),
                (4, 4, 14, 1)
            );
        }
    }
}

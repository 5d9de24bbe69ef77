//! GPU plumbing for lightprop: a headless wgpu device on whatever adapter the machine has
//! (a hardware GPU, or Mesa's lavapipe / llvmpipe), WGSL composition with `#include` and naga
//! validation that names file and line, binding and struct-layout reflection ([`reflect`]),
//! and texture readback.

mod context;
mod readback;
pub mod reflect;
mod shader;
mod texture;

pub use context::{AdapterChoice, DeviceScopes, GpuContext, GpuError, scoped};
pub use readback::{ReadbackError, read_texture_f32};
pub use shader::{
    Composed, Location, ShaderError, ShaderLibrary, Validated, compose, has_entry_point,
    validate_module, validate_wgsl,
};
pub use texture::{VolumeTexel, bytes_per_texel, upload_2d_rgba8, upload_3d};

//! Composes and validates every WGSL file of shaders/soft_shadow/ with naga at build time: an
//! invalid shader fails the build with `file:line:col: message`.
fn main() {
    lightprop_wgsl::build::validate_crate_shaders("soft_shadow");
}

//! Composes and validates every WGSL file of shaders/kit/ with naga at build time: an invalid
//! shader fails the build with `file:line:col: message`.
fn main() {
    lightprop_wgsl::build::validate_crate_shaders("kit");
}

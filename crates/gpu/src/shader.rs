//! WGSL composition. A line `#include "crate/file.wgsl"` is replaced by that file's text
//! (each file at most once per module). Errors from naga are mapped back to the original file
//! and line. Composition and validation live in `lightprop-wgsl` (no wgpu), which the pass
//! crates' build scripts also run; this module adds the library of embedded files, wgpu
//! shader modules and binding reflection ([`crate::reflect`]).
pub use lightprop_wgsl::{
    Composed, Location, ShaderError, compose, has_entry_point, validate_module, validate_wgsl,
};

use crate::reflect::Reflected;

/// A set of named WGSL files (typically embedded with `include_str!`), from which shader
/// modules are composed.
#[derive(Debug, Clone, Default)]
pub struct ShaderLibrary {
    files: Vec<(&'static str, &'static str)>,
}

/// A composed shader naga validated, with what reflection needs.
#[derive(Debug)]
pub struct Validated {
    /// The shader's library name.
    pub name: String,
    pub composed: Composed,
    pub module: naga::Module,
    pub info: naga::valid::ModuleInfo,
}

impl Validated {
    /// Reflection over this module ([`Reflected::check_bindings`], struct layouts).
    pub fn reflect(&self) -> Reflected<'_> {
        Reflected {
            shader: &self.name,
            composed: &self.composed,
            module: &self.module,
            info: &self.info,
        }
    }

    /// A wgpu shader module of the composed text.
    pub fn create_module(&self, device: &wgpu::Device) -> wgpu::ShaderModule {
        device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(&self.name),
            source: wgpu::ShaderSource::Wgsl(self.composed.text.as_str().into()),
        })
    }
}

impl ShaderLibrary {
    /// A library over `(name, text)` pairs; names look like `compositor/eye.wgsl`.
    pub fn new(files: &[&[(&'static str, &'static str)]]) -> Self {
        ShaderLibrary {
            files: files.iter().flat_map(|f| f.iter().copied()).collect(),
        }
    }

    /// This library with `extra` files added (a pipeline's feature modules, say); a name it
    /// has already keeps its text.
    pub fn with(&self, extra: &[(&'static str, &'static str)]) -> Self {
        let mut files = self.files.clone();
        files.extend(
            extra
                .iter()
                .filter(|(n, _)| self.lookup(n).is_none())
                .copied(),
        );
        ShaderLibrary { files }
    }

    fn lookup(&self, name: &str) -> Option<&'static str> {
        self.files.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
    }

    /// Compose and validate `name`.
    pub fn composed(&self, name: &str) -> Result<Composed, ShaderError> {
        Ok(self.validated(name)?.composed)
    }

    /// Compose and validate `name`, keeping naga's module for reflection.
    pub fn validated(&self, name: &str) -> Result<Validated, ShaderError> {
        let composed = compose(name, &|n| self.lookup(n))?;
        let (module, info) = validate_module(&composed)?;
        Ok(Validated {
            name: name.to_string(),
            composed,
            module,
            info,
        })
    }

    /// Compose, validate and create a shader module.
    pub fn module(
        &self,
        device: &wgpu::Device,
        name: &str,
    ) -> Result<wgpu::ShaderModule, ShaderError> {
        Ok(self.validated(name)?.create_module(device))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_included_file_and_line() {
        let files: &[(&str, &str)] = &[
            (
                "a/main.wgsl",
                "#include \"a/lib.wgsl\"\n@compute @workgroup_size(1) fn main() { let x = f(); }\n",
            ),
            ("a/lib.wgsl", "fn f() -> f32 {\n  return 1.0 + true;\n}\n"),
        ];
        let lib = ShaderLibrary::new(&[files]);
        let err = lib.composed("a/main.wgsl").unwrap_err().to_string();
        assert!(err.starts_with("a/lib.wgsl:2:"), "{err}");
    }

    #[test]
    fn missing_include_is_named() {
        let files: &[(&str, &str)] = &[("a/main.wgsl", "\n#include \"a/nope.wgsl\"\n")];
        let err = ShaderLibrary::new(&[files])
            .composed("a/main.wgsl")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("a/main.wgsl:2") && err.contains("a/nope.wgsl"),
            "{err}"
        );
    }
}

//! WGSL composition. A line `#include "crate/file.wgsl"` is replaced by that file's text
//! (each file at most once per module). Errors from naga are mapped back to the original file
//! and line.
use std::collections::HashSet;

/// A shader that did not compose or validate.
#[derive(Debug, thiserror::Error)]
pub enum ShaderError {
    /// An include names a file the library does not have.
    #[error(
        "{file}:{line}: #include \"{missing}\": no such shader; known shaders are under shaders/<crate>/"
    )]
    MissingInclude {
        file: String,
        line: usize,
        missing: String,
    },
    /// naga rejected the composed module.
    #[error("{file}:{line}:{col}: {message}")]
    Invalid {
        file: String,
        line: usize,
        col: usize,
        message: String,
    },
    /// The library does not hold the requested shader.
    #[error("no shader named `{0}`")]
    Unknown(String),
}

/// Composed WGSL and, per output line, the (file, line) it came from.
#[derive(Debug, Clone)]
pub struct Composed {
    pub text: String,
    pub origin: Vec<(String, usize)>,
}

/// Compose `name`, fetching files through `lookup`.
pub fn compose<'a>(
    name: &str,
    lookup: &dyn Fn(&str) -> Option<&'a str>,
) -> Result<Composed, ShaderError> {
    let mut out = Composed {
        text: String::new(),
        origin: Vec::new(),
    };
    let mut seen = HashSet::new();
    let root = lookup(name).ok_or_else(|| ShaderError::Unknown(name.to_string()))?;
    append(name, root, lookup, &mut seen, &mut out)?;
    Ok(out)
}

fn append<'a>(
    name: &str,
    text: &str,
    lookup: &dyn Fn(&str) -> Option<&'a str>,
    seen: &mut HashSet<String>,
    out: &mut Composed,
) -> Result<(), ShaderError> {
    seen.insert(name.to_string());
    for (i, line) in text.lines().enumerate() {
        if let Some(rest) = line.trim_start().strip_prefix("#include") {
            let inc = rest.trim().trim_matches('"');
            if seen.contains(inc) {
                continue;
            }
            let body = lookup(inc).ok_or_else(|| ShaderError::MissingInclude {
                file: name.to_string(),
                line: i + 1,
                missing: inc.to_string(),
            })?;
            append(inc, body, lookup, seen, out)?;
        } else {
            out.text.push_str(line);
            out.text.push('\n');
            out.origin.push((name.to_string(), i + 1));
        }
    }
    Ok(())
}

/// Parse and validate composed WGSL with naga, naming the original file and line on error.
pub fn validate_wgsl(c: &Composed) -> Result<naga::Module, ShaderError> {
    let locate = |offset: Option<u32>, message: String| {
        let (line, col) = match offset {
            Some(o) => {
                let before = &c.text[..(o as usize).min(c.text.len())];
                (
                    before.matches('\n').count(),
                    before.len() - before.rfind('\n').map_or(0, |p| p + 1) + 1,
                )
            }
            None => (0, 1),
        };
        let (file, l) = c
            .origin
            .get(line)
            .cloned()
            .unwrap_or_else(|| ("<composed>".into(), line + 1));
        ShaderError::Invalid {
            file,
            line: l,
            col,
            message,
        }
    };
    let module = naga::front::wgsl::parse_str(&c.text).map_err(|e| {
        let off = e.location(&c.text).map(|l| l.offset);
        locate(off, e.message().to_string())
    })?;
    let mut v = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    );
    v.validate(&module).map_err(|e| {
        let off = e
            .spans()
            .filter_map(|(s, _)| s.to_range())
            .last()
            .map(|r| r.start as u32);
        let mut message = e.as_inner().to_string();
        let mut source = std::error::Error::source(e.as_inner());
        while let Some(s) = source {
            message.push_str(": ");
            message.push_str(&s.to_string());
            source = s.source();
        }
        locate(off, message)
    })?;
    Ok(module)
}

/// A set of named WGSL files (typically embedded with `include_str!`), from which shader
/// modules are composed.
#[derive(Debug, Clone, Default)]
pub struct ShaderLibrary {
    files: Vec<(&'static str, &'static str)>,
}

impl ShaderLibrary {
    /// A library over `(name, text)` pairs; names look like `compositor/eye.wgsl`.
    pub fn new(files: &[&[(&'static str, &'static str)]]) -> Self {
        ShaderLibrary {
            files: files.iter().flat_map(|f| f.iter().copied()).collect(),
        }
    }

    fn lookup(&self, name: &str) -> Option<&'static str> {
        self.files.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
    }

    /// Compose and validate `name`.
    pub fn composed(&self, name: &str) -> Result<Composed, ShaderError> {
        let c = compose(name, &|n| self.lookup(n))?;
        validate_wgsl(&c)?;
        Ok(c)
    }

    /// Compose, validate and create a shader module.
    pub fn module(
        &self,
        device: &wgpu::Device,
        name: &str,
    ) -> Result<wgpu::ShaderModule, ShaderError> {
        let c = self.composed(name)?;
        Ok(device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(name),
            source: wgpu::ShaderSource::Wgsl(c.text.into()),
        }))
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

//! WGSL composition and validation without wgpu, cheap enough for build scripts.
//!
//! A line `#include "crate/file.wgsl"` is replaced by that file's text (each file at most once
//! per module). naga parses and validates the composed module; its errors are mapped back to
//! the original file and line. [`build`] runs this over a crate's shaders from its `build.rs`,
//! so an invalid shader fails the build, naming `file:line`.
use std::collections::HashSet;

pub mod build;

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

/// Where a byte offset of composed text came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    pub file: String,
    /// 1-based line in `file`.
    pub line: usize,
    /// 1-based column (bytes).
    pub col: usize,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.col)
    }
}

impl Composed {
    /// The original file, line and column of byte `offset` of [`Composed::text`] (`None`:
    /// the start of the module).
    pub fn locate(&self, offset: Option<u32>) -> Location {
        let (line, col) = match offset {
            Some(o) => {
                let before = &self.text[..(o as usize).min(self.text.len())];
                (
                    before.matches('\n').count(),
                    before.len() - before.rfind('\n').map_or(0, |p| p + 1) + 1,
                )
            }
            None => (0, 1),
        };
        let (file, line) = self
            .origin
            .get(line)
            .cloned()
            .unwrap_or_else(|| ("<composed>".into(), line + 1));
        Location { file, line, col }
    }

    /// The original location of a naga span.
    pub fn locate_span(&self, span: naga::Span) -> Location {
        self.locate(span.to_range().map(|r| r.start as u32))
    }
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
    validate_module(c).map(|(module, _)| module)
}

/// [`validate_wgsl`], also returning naga's analysis (which globals each entry point uses).
pub fn validate_module(
    c: &Composed,
) -> Result<(naga::Module, naga::valid::ModuleInfo), ShaderError> {
    let invalid = |offset: Option<u32>, message: String| {
        let Location { file, line, col } = c.locate(offset);
        ShaderError::Invalid {
            file,
            line,
            col,
            message,
        }
    };
    let module = naga::front::wgsl::parse_str(&c.text).map_err(|e| {
        let off = e.location(&c.text).map(|l| l.offset);
        invalid(off, e.message().to_string())
    })?;
    let mut v = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    );
    let info = v.validate(&module).map_err(|e| {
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
        invalid(off, message)
    })?;
    Ok((module, info))
}

/// Whether `text` declares an entry point (a shader of its own rather than a file others
/// include).
pub fn has_entry_point(text: &str) -> bool {
    ["@vertex", "@fragment", "@compute"]
        .iter()
        .any(|a| text.contains(a))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn composed(
        files: &[(&'static str, &'static str)],
        name: &str,
    ) -> Result<Composed, ShaderError> {
        let c = compose(name, &|n| files.iter().find(|f| f.0 == n).map(|f| f.1))?;
        validate_wgsl(&c)?;
        Ok(c)
    }

    #[test]
    fn errors_name_the_included_file_and_line() {
        let files: &[(&str, &str)] = &[
            (
                "a/main.wgsl",
                "#include \"a/lib.wgsl\"\n@compute @workgroup_size(1) fn main() { let x = f(); }\n",
            ),
            ("a/lib.wgsl", "fn f() -> f32 {\n  return 1.0 + true;\n}\n"),
        ];
        let err = composed(files, "a/main.wgsl").unwrap_err().to_string();
        assert!(err.starts_with("a/lib.wgsl:2:"), "{err}");
    }

    #[test]
    fn missing_include_is_named() {
        let files: &[(&str, &str)] = &[("a/main.wgsl", "\n#include \"a/nope.wgsl\"\n")];
        let err = composed(files, "a/main.wgsl").unwrap_err().to_string();
        assert!(
            err.contains("a/main.wgsl:2") && err.contains("a/nope.wgsl"),
            "{err}"
        );
    }

    #[test]
    fn spans_locate_to_the_original_line() {
        let files: &[(&str, &str)] = &[
            (
                "a/main.wgsl",
                "#include \"a/lib.wgsl\"\n\nvar<private> y: f32;\n",
            ),
            ("a/lib.wgsl", "// lib\nvar<private> x: f32;\n"),
        ];
        let c = composed(files, "a/main.wgsl").unwrap();
        let module = validate_wgsl(&c).unwrap();
        let at: Vec<String> = module
            .global_variables
            .iter()
            .map(|(h, _)| {
                let l = c.locate_span(module.global_variables.get_span(h));
                format!("{}:{}", l.file, l.line)
            })
            .collect();
        assert_eq!(at, ["a/lib.wgsl:2", "a/main.wgsl:3"]);
    }
}

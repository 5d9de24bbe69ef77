//! docs/ARCHITECTURE.md names only what exists: every backticked file or folder is in the
//! tree, every crate is a workspace package, and every type, function, constant, field or
//! resource name is defined in the sources (Rust, WGSL) or named by a pipeline. Code snippets
//! (backticks holding spaces, brackets or punctuation) are not checked.

use super::harness::root;
use std::collections::BTreeSet;
use std::path::Path;

/// Every word a source file defines: items after `fn`, `struct`, `enum`, `trait`, `type`,
/// `const`, `static`, `mod`, `override`, `var<...>`; fields and variants at the start of a
/// line; and the words quoted as string literals (resource and slot names).
#[derive(Default)]
struct Index {
    defined: BTreeSet<String>,
    quoted: BTreeSet<String>,
    packages: BTreeSet<String>,
}

fn ident_prefix(s: &str) -> &str {
    let end = s
        .char_indices()
        .find(|(_, c)| !(c.is_alphanumeric() || *c == '_'))
        .map_or(s.len(), |(i, _)| i);
    &s[..end]
}

impl Index {
    fn add_source(&mut self, text: &str) {
        const KEYWORDS: [&str; 10] = [
            "fn", "struct", "enum", "trait", "type", "const", "static", "mod", "override", "alias",
        ];
        for line in text.lines() {
            let words: Vec<&str> = line
                .split(|c: char| c.is_whitespace() || c == '>')
                .filter(|w| !w.is_empty())
                .collect();
            for pair in words.windows(2) {
                if KEYWORDS.contains(&pair[0]) || pair[0].starts_with("var<") {
                    let name = ident_prefix(pair[1]);
                    if !name.is_empty() {
                        self.defined.insert(name.to_owned());
                    }
                }
            }
            // `pub name: T`, `name: T,`, `Variant,`, `Variant(..)`, `Variant {`
            let t = line.trim_start();
            let t = t.strip_prefix("pub(crate) ").unwrap_or(t);
            let t = t.strip_prefix("pub ").unwrap_or(t);
            let name = ident_prefix(t);
            if !name.is_empty()
                && t[name.len()..]
                    .trim_start()
                    .starts_with([':', '(', '{', ','])
            {
                self.defined.insert(name.to_owned());
            }
            for piece in line.split('"').skip(1).step_by(2) {
                self.quoted.insert(piece.to_owned());
            }
        }
    }

    fn knows(&self, word: &str) -> bool {
        self.defined.contains(word)
            || self.quoted.contains(word)
            || self.packages.contains(word)
            || self.packages.contains(&word.replace('_', "-"))
    }
}

fn walk(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name();
        if path.is_dir() {
            if name != "target" && name != ".git" {
                walk(&path, out);
            }
        } else {
            out.push(path);
        }
    }
}

fn index(root: &Path) -> Index {
    let mut index = Index::default();
    let mut files = Vec::new();
    for dir in [
        "crates",
        "src",
        "tests",
        "xtask",
        "shaders",
        "pipelines",
        "benches",
    ] {
        walk(&root.join(dir), &mut files);
    }
    files.push(root.join("Cargo.toml"));
    // This file names missing things on purpose.
    files.retain(|f| !f.ends_with("tests/integration/docs.rs"));
    for file in files {
        let ext = file.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !matches!(ext, "rs" | "wgsl" | "ron" | "toml") {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap_or_default();
        if ext == "toml" {
            for line in text.lines() {
                if let Some(name) = line.trim().strip_prefix("name = \"") {
                    let name = name.trim_end_matches('"');
                    index.packages.insert(name.to_owned());
                    if let Some(short) = name.strip_prefix("lightprop-") {
                        index.packages.insert(short.to_owned());
                    }
                }
            }
        } else {
            index.add_source(&text);
        }
    }
    index
}

/// The backticked spans of `text` outside fenced code blocks.
fn spans(text: &str) -> Vec<String> {
    let mut prose = String::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if !fenced {
            prose.push_str(line);
            prose.push('\n');
        }
    }
    prose
        .split('`')
        .skip(1)
        .step_by(2)
        .map(|s| s.replace('\n', " "))
        .collect()
}

/// What is wrong with one span, if anything; `None` also for spans that are code.
fn check(root: &Path, index: &Index, span: &str) -> Option<String> {
    let is_path = span.contains('/')
        || [".rs", ".wgsl", ".ron", ".md", ".toml", ".json"]
            .iter()
            .any(|e| span.ends_with(e));
    if is_path {
        if span.contains(['<', ' ', '#']) {
            return None;
        }
        let path = span.trim_end_matches('/');
        let candidates = [
            root.join(path),
            root.join("docs").join(path),
            root.join("shaders").join(path),
            root.join("pipelines").join(path),
        ];
        let found = if let Some((dir, pattern)) = path.rsplit_once("/*") {
            std::fs::read_dir(root.join(dir)).is_ok_and(|mut entries| {
                entries.any(|e| e.is_ok_and(|e| e.file_name().to_string_lossy().ends_with(pattern)))
            })
        } else {
            candidates.iter().any(|p| p.exists())
        };
        return (!found).then(|| format!("`{span}`: no such file or folder"));
    }
    let word_path = span
        .split("::")
        .all(|w| !w.is_empty() && ident_prefix(w) == w);
    if span.contains('-') && ident_prefix(&span.replace('-', "_")) == span.replace('-', "_") {
        return (!index.packages.contains(span)).then(|| format!("`{span}`: no such crate"));
    }
    if !word_path {
        return None;
    }
    let unknown: Vec<&str> = span.split("::").filter(|w| !index.knows(w)).collect();
    (!unknown.is_empty()).then(|| format!("`{span}`: nothing defines {}", unknown.join(", ")))
}

#[test]
fn architecture_names_only_what_exists() {
    let root = root();
    let text = std::fs::read_to_string(root.join("docs/ARCHITECTURE.md")).expect("reads");
    let index = index(&root);
    let spans = spans(&text);
    assert!(spans.len() > 50, "found only {} spans", spans.len());
    let problems: Vec<String> = spans
        .iter()
        .filter_map(|s| check(&root, &index, s))
        .collect();
    assert!(
        problems.is_empty(),
        "docs/ARCHITECTURE.md names what does not exist:\n{}",
        problems.join("\n")
    );
    let lines = text.lines().count();
    assert!(
        lines <= 170,
        "docs/ARCHITECTURE.md has {lines} lines; keep it to the structure (about 150)"
    );
}

#[test]
fn the_check_catches_what_is_missing() {
    let root = root();
    let index = index(&root);
    for missing in [
        "crates/nowhere/src/lib.rs",
        "NoSuchPassKind",
        "kit::no_such_helper",
        "lightprop-nowhere",
        "stale_design.md",
    ] {
        assert!(check(&root, &index, missing).is_some(), "{missing} passed");
    }
    for present in [
        "crates/kit/src/pass.rs",
        "SeparableBlur",
        "kit::render_pipeline",
        "lightprop-bench",
        "frame.md",
        "light_next",
    ] {
        assert_eq!(check(&root, &index, present), None, "{present}");
    }
}

/// README.md's "Writing a pipeline" example compiles as the pipelines the project ships do.
#[test]
fn the_readme_pipeline_example_compiles() {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README.md");
    let section = readme
        .split("## Writing a pipeline")
        .nth(1)
        .expect("a `Writing a pipeline` section");
    let example = section
        .split("```ron\n")
        .nth(1)
        .and_then(|rest| rest.split("\n```").next())
        .expect("a ```ron block in it");
    let pipeline = lightprop::PipelineFile::parse("README.md", example)
        .unwrap_or_else(|e| panic!("README.md's example: {e}"));
    let graph = lightprop::compile_pipeline(&pipeline, (64, 64), &[])
        .unwrap_or_else(|e| panic!("README.md's example: {e}"));
    assert!(
        graph.light_loop().is_some(),
        "the example shows the light loop"
    );
}

//! A minimal XML writer: nested elements with attributes, indented two spaces, comments.
use std::fmt::Write;

/// XML text under construction.
#[derive(Debug, Default)]
pub(crate) struct Xml {
    out: String,
    open: Vec<String>,
}

/// Escape text for an attribute value or a comment's neighbourhood.
pub(crate) fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            c => o.push(c),
        }
    }
    o
}

impl Xml {
    pub(crate) fn new() -> Self {
        Xml {
            out: "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n".to_owned(),
            open: Vec::new(),
        }
    }

    fn indent(&mut self) {
        for _ in 0..self.open.len() {
            self.out.push_str("  ");
        }
    }

    fn tag(&mut self, name: &str, attrs: &[(&str, &str)], end: &str) {
        self.indent();
        self.out.push('<');
        self.out.push_str(name);
        for (k, v) in attrs {
            let _ = write!(self.out, " {k}=\"{}\"", escape(v));
        }
        self.out.push_str(end);
        self.out.push('\n');
    }

    /// `<name attrs>`; children follow until [`Xml::close`].
    pub(crate) fn open(&mut self, name: &str, attrs: &[(&str, &str)]) {
        self.tag(name, attrs, ">");
        self.open.push(name.to_owned());
    }

    /// Close the innermost open element.
    pub(crate) fn close(&mut self) {
        if let Some(name) = self.open.pop() {
            self.indent();
            let _ = writeln!(self.out, "</{name}>");
        }
    }

    /// `<name attrs/>`.
    pub(crate) fn leaf(&mut self, name: &str, attrs: &[(&str, &str)]) {
        self.tag(name, attrs, "/>");
    }

    /// `<!-- text -->` (a `--` inside is broken up, which XML forbids in comments).
    pub(crate) fn comment(&mut self, text: &str) {
        self.indent();
        let _ = writeln!(self.out, "<!-- {} -->", text.replace("--", "- -"));
    }

    /// A typed property: `<kind name="name" value="value"/>`.
    pub(crate) fn prop(&mut self, kind: &str, name: &str, value: &str) {
        self.leaf(kind, &[("name", name), ("value", value)]);
    }

    /// The finished document (closing any element still open).
    pub(crate) fn finish(mut self) -> String {
        while !self.open.is_empty() {
            self.close();
        }
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nests_and_escapes() {
        let mut x = Xml::new();
        x.open("scene", &[("version", "3.0.0")]);
        x.comment("a -- b");
        x.prop("string", "filename", "a&b\"<c>.obj");
        let s = x.finish();
        assert!(s.contains("  <string name=\"filename\" value=\"a&amp;b&quot;&lt;c&gt;.obj\"/>"));
        assert!(s.contains("<!-- a - - b -->"));
        assert!(s.trim_end().ends_with("</scene>"));
    }
}

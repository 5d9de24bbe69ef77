//! lightprop's one reader of RON text that keeps the byte span of every value: a sweep finds a
//! parameter in a pipeline file and replaces just its text (comments and layout stay), and the
//! frame graph and the sweeps name the line and column of what an error is about (the node a
//! `name:` field names, the first `buffers:` key). serde's `ron` reads the values; this reads
//! where they are.
//!
//! Written here rather than taken from a crate: `ron` 0.11 keeps spans only for its errors, and
//! no maintained crate keeps the spans of every value of RON text.
//!
//! It reads the RON that lightprop's files use: named and unnamed tuples and structs
//! (`Node(name: "a")`, `(1.0, 2.0)`), lists, maps, strings (also raw), chars, and atoms
//! (numbers, identifiers, `true`); `//` and `/* */` comments.

use std::ops::Range;

/// One value and where it lies in the text.
#[derive(Clone, Debug, PartialEq)]
pub struct Value {
    /// Byte range of the whole value.
    pub span: Range<usize>,
    /// What it is.
    pub kind: Kind,
}

/// The shape of a value.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    /// A number, identifier, boolean or char: its text is the span.
    Atom,
    /// A string literal, decoded.
    Str(String),
    /// `[a, b]`.
    List(Vec<Value>),
    /// `{k: v}`.
    Map(Vec<(Value, Value)>),
    /// `Name(...)` or `(...)`: a struct (keyed fields), a tuple or a variant.
    Tuple {
        /// The name before the parenthesis, if any.
        name: Option<String>,
        /// Byte offset of `(`.
        open: usize,
        /// Byte offset of `)`.
        close: usize,
        /// The fields in order.
        fields: Vec<Field>,
    },
}

/// One field of a tuple: `key: value`, or a positional value.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// The key and its byte range, for `key: value`.
    pub key: Option<(String, Range<usize>)>,
    /// The value.
    pub value: Value,
}

impl Value {
    /// The value's text.
    pub fn text<'t>(&self, source: &'t str) -> &'t str {
        &source[self.span.clone()]
    }

    /// The keyed field `key` of a tuple.
    pub fn field(&self, key: &str) -> Option<&Field> {
        match &self.kind {
            Kind::Tuple { fields, .. } => fields
                .iter()
                .find(|f| f.key.as_ref().is_some_and(|(k, _)| k == key)),
            _ => None,
        }
    }

    /// The tuple's name (`Node`, `SliceLoop`), or the identifier of an atom.
    pub fn name<'a>(&'a self, source: &'a str) -> Option<&'a str> {
        match &self.kind {
            Kind::Tuple { name, .. } => name.as_deref(),
            Kind::Atom => {
                let t = self.text(source);
                t.starts_with(|c: char| c.is_alphabetic() || c == '_')
                    .then_some(t)
            }
            _ => None,
        }
    }

    /// The decoded string of a string literal.
    pub fn as_str(&self) -> Option<&str> {
        match &self.kind {
            Kind::Str(s) => Some(s),
            _ => None,
        }
    }

    /// Every keyed field in this value and below it, in the order of their keys in the text.
    pub fn keyed(&self) -> Vec<Keyed> {
        let mut out = Vec::new();
        self.collect_keyed(&mut out);
        out
    }

    fn collect_keyed(&self, out: &mut Vec<Keyed>) {
        match &self.kind {
            Kind::Atom | Kind::Str(_) => {}
            Kind::List(items) => items.iter().for_each(|v| v.collect_keyed(out)),
            Kind::Map(entries) => entries.iter().for_each(|(k, v)| {
                k.collect_keyed(out);
                v.collect_keyed(out);
            }),
            Kind::Tuple { fields, .. } => {
                for f in fields {
                    if let Some((key, span)) = &f.key {
                        out.push(Keyed::of(key, span, &f.value));
                    }
                    f.value.collect_keyed(out);
                }
            }
        }
    }

    /// The entry of a map whose key is the string `key`.
    pub fn map_entry(&self, key: &str) -> Option<&(Value, Value)> {
        match &self.kind {
            Kind::Map(entries) => entries.iter().find(|(k, _)| k.as_str() == Some(key)),
            _ => None,
        }
    }
}

/// A syntax error at a byte offset.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntaxError {
    /// Byte offset.
    pub at: usize,
    /// What was expected.
    pub message: String,
    /// The keyed fields read before the error, in the order they finished: what the text said
    /// so far (which node an error is in, say).
    pub keyed: Vec<Keyed>,
}

/// A `key: value` field of a tuple, as [`Value::keyed`] and [`SyntaxError::keyed`] list them.
#[derive(Clone, Debug, PartialEq)]
pub struct Keyed {
    /// The key.
    pub key: String,
    /// Byte range of the key.
    pub key_span: Range<usize>,
    /// Byte range of the value.
    pub value_span: Range<usize>,
    /// The value, decoded, when it is a string literal.
    pub string: Option<String>,
}

impl Keyed {
    fn of(key: &str, key_span: &Range<usize>, value: &Value) -> Keyed {
        Keyed {
            key: key.to_owned(),
            key_span: key_span.clone(),
            value_span: value.span.clone(),
            string: value.as_str().map(str::to_owned),
        }
    }
}

/// 1-based line and column (in characters) of byte offset `at` of `text`.
pub fn line_col(text: &str, at: usize) -> (usize, usize) {
    let at = at.min(text.len());
    let before = &text[..at];
    let line = 1 + before.matches('\n').count();
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, 1 + before[start..].chars().count())
}

/// Reads the one value that `text` holds (comments and whitespace around it allowed).
pub fn parse(text: &str) -> Result<Value, SyntaxError> {
    let mut r = Reader {
        text,
        at: 0,
        keyed: Vec::new(),
    };
    r.skip();
    // RON files may start with `#![enable(...)]` attributes.
    while r.text[r.at..].starts_with("#!") {
        match r.text[r.at..].find(']') {
            Some(end) => r.at += end + 1,
            None => return Err(r.error("an attribute `#![...]` that ends with `]`")),
        }
        r.skip();
    }
    let value = r.value()?;
    r.skip();
    if r.at != text.len() {
        return Err(r.error("the end of the file after the value"));
    }
    Ok(value)
}

struct Reader<'t> {
    text: &'t str,
    at: usize,
    /// Keyed fields read so far, for errors.
    keyed: Vec<Keyed>,
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

impl Reader<'_> {
    fn error(&self, expected: &str) -> SyntaxError {
        let found = self.text[self.at..].chars().next();
        SyntaxError {
            at: self.at,
            message: match found {
                Some(c) => format!("expected {expected}, found `{c}`"),
                None => format!("expected {expected}, found the end of the text"),
            },
            keyed: self.keyed.clone(),
        }
    }

    fn peek(&self) -> Option<char> {
        self.text[self.at..].chars().next()
    }

    fn skip(&mut self) {
        loop {
            let rest = &self.text[self.at..];
            let trimmed = rest.trim_start();
            self.at += rest.len() - trimmed.len();
            if trimmed.starts_with("//") {
                self.at += trimmed.find('\n').unwrap_or(trimmed.len());
            } else if trimmed.starts_with("/*") {
                // RON block comments nest.
                let mut depth = 0usize;
                let mut i = 0;
                let b = trimmed.as_bytes();
                while i < b.len() {
                    if b[i..].starts_with(b"/*") {
                        depth += 1;
                        i += 2;
                    } else if b[i..].starts_with(b"*/") {
                        depth -= 1;
                        i += 2;
                        if depth == 0 {
                            break;
                        }
                    } else {
                        i += 1;
                    }
                }
                self.at += i;
            } else {
                return;
            }
        }
    }

    fn value(&mut self) -> Result<Value, SyntaxError> {
        let start = self.at;
        let c = self.peek().ok_or_else(|| self.error("a value"))?;
        let kind = match c {
            '"' => Kind::Str(self.string()?),
            'r' if self.text[self.at + 1..].starts_with(['"', '#']) => {
                Kind::Str(self.raw_string()?)
            }
            '\'' => {
                self.at += 1;
                if self.peek() == Some('\\') {
                    self.at += 1;
                }
                self.at += self.peek().map_or(0, char::len_utf8);
                if self.peek() != Some('\'') {
                    return Err(self.error("`'` closing a char"));
                }
                self.at += 1;
                Kind::Atom
            }
            '[' => {
                self.at += 1;
                let items = self.sequence(']', |r| r.value())?;
                Kind::List(items)
            }
            '{' => {
                self.at += 1;
                let entries = self.sequence('}', |r| {
                    let k = r.value()?;
                    r.skip();
                    if r.peek() != Some(':') {
                        return Err(r.error("`:` after a map key"));
                    }
                    r.at += 1;
                    r.skip();
                    Ok((k, r.value()?))
                })?;
                Kind::Map(entries)
            }
            '(' => self.tuple(None)?,
            c if c.is_alphabetic() || c == '_' => {
                let name = self.ident();
                let after_name = self.at;
                self.skip();
                if self.peek() == Some('(') {
                    self.tuple(Some(name))?
                } else {
                    self.at = after_name;
                    Kind::Atom
                }
            }
            c if c.is_ascii_digit() || matches!(c, '-' | '+' | '.') => {
                // Characters, not bytes: an identifier character may be wider than one.
                while let Some(c) = self
                    .peek()
                    .filter(|&c| is_ident(c) || matches!(c, '.' | '-' | '+'))
                {
                    self.at += c.len_utf8();
                }
                Kind::Atom
            }
            _ => return Err(self.error("a value")),
        };
        Ok(Value {
            span: start..self.at,
            kind,
        })
    }

    fn ident(&mut self) -> String {
        let start = self.at;
        while self.peek().is_some_and(is_ident) {
            self.at += self.peek().map_or(1, char::len_utf8);
        }
        self.text[start..self.at].to_owned()
    }

    /// Items up to `close`, comma-separated, a trailing comma allowed; `self.at` is past the
    /// opening bracket.
    fn sequence<T>(
        &mut self,
        close: char,
        mut item: impl FnMut(&mut Self) -> Result<T, SyntaxError>,
    ) -> Result<Vec<T>, SyntaxError> {
        let mut items = Vec::new();
        loop {
            self.skip();
            if self.peek() == Some(close) {
                self.at += 1;
                return Ok(items);
            }
            items.push(item(self)?);
            self.skip();
            match self.peek() {
                Some(',') => self.at += 1,
                Some(c) if c == close => {}
                _ => return Err(self.error(&format!("`,` or `{close}`"))),
            }
        }
    }

    fn tuple(&mut self, name: Option<String>) -> Result<Kind, SyntaxError> {
        let open = self.at;
        self.at += 1;
        let fields = self.sequence(')', |r| {
            // `key: value` (but not `a::b`), else a positional value.
            let save = r.at;
            if r.peek().is_some_and(|c| c.is_alphabetic() || c == '_') {
                let key_start = r.at;
                let key = r.ident();
                let key_end = r.at;
                r.skip();
                if r.peek() == Some(':') && !r.text[r.at..].starts_with("::") {
                    r.at += 1;
                    r.skip();
                    let value = r.value()?;
                    let key_span = key_start..key_end;
                    r.keyed.push(Keyed::of(&key, &key_span, &value));
                    return Ok(Field {
                        key: Some((key, key_span)),
                        value,
                    });
                }
                r.at = save;
            }
            Ok(Field {
                key: None,
                value: r.value()?,
            })
        })?;
        Ok(Kind::Tuple {
            name,
            open,
            close: self.at - 1,
            fields,
        })
    }

    fn string(&mut self) -> Result<String, SyntaxError> {
        let start = self.at;
        self.at += 1;
        let mut out = String::new();
        let mut chars = self.text[self.at..].char_indices();
        while let Some((i, c)) = chars.next() {
            match c {
                '"' => {
                    self.at += i + 1;
                    return Ok(out);
                }
                '\\' => match chars.next() {
                    Some((_, 'n')) => out.push('\n'),
                    Some((_, 't')) => out.push('\t'),
                    Some((_, 'r')) => out.push('\r'),
                    Some((_, '0')) => out.push('\0'),
                    Some((_, other)) => out.push(other),
                    None => break,
                },
                c => out.push(c),
            }
        }
        self.at = start;
        Err(self.error("a string closed by `\"`"))
    }

    fn raw_string(&mut self) -> Result<String, SyntaxError> {
        let start = self.at;
        self.at += 1;
        let hashes = self.text[self.at..]
            .chars()
            .take_while(|&c| c == '#')
            .count();
        self.at += hashes;
        if self.peek() != Some('"') {
            return Err(self.error("`\"` opening a raw string"));
        }
        self.at += 1;
        let close = format!("\"{}", "#".repeat(hashes));
        match self.text[self.at..].find(&close) {
            Some(end) => {
                let s = self.text[self.at..self.at + end].to_owned();
                self.at += end + close.len();
                Ok(s)
            }
            None => {
                self.at = start;
                Err(self.error("a raw string closed by `\"`"))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_pipeline_with_spans() {
        let text = "// c\nPipeline(\n  name: \"p\", /* x */\n  buffers: {\"light\": (scale: 1.0)},\n  frame: [Node(name: \"plan\", pass: SlicePlanner(spacing: VoxelSpacing(1.0))), Node(name: \"r\", pass: Resolve)],\n)";
        let v = parse(text).unwrap();
        assert_eq!(v.name(text), Some("Pipeline"));
        assert_eq!(v.field("name").unwrap().value.as_str(), Some("p"));
        let (_, light) = v
            .field("buffers")
            .unwrap()
            .value
            .map_entry("light")
            .unwrap();
        assert_eq!(light.field("scale").unwrap().value.text(text), "1.0");
        let Kind::List(nodes) = &v.field("frame").unwrap().value.kind else {
            panic!("list")
        };
        let pass = &nodes[0].field("pass").unwrap().value;
        assert_eq!(pass.name(text), Some("SlicePlanner"));
        let spacing = &pass.field("spacing").unwrap().value;
        assert_eq!(spacing.text(text), "VoxelSpacing(1.0)");
        assert_eq!(line_col(text, spacing.span.start), (5, 58));
        assert_eq!(
            nodes[1].field("pass").unwrap().value.name(text),
            Some("Resolve")
        );
    }

    #[test]
    fn reports_where_it_stops() {
        let e = parse("Sweep(\n  a: [1, 2,\n)").unwrap_err();
        assert_eq!(line_col("Sweep(\n  a: [1, 2,\n)", e.at), (3, 1));
        assert!(parse("(a: \"open)").is_err());
        assert!(parse("(a: 1) x").is_err());
    }

    #[test]
    fn lists_keyed_fields_in_text_order_also_before_an_error() {
        let text = "P(frame: [N(name: \"a\"), N(name: \"b\", pass: X(k: 1))])";
        let v = parse(text).unwrap();
        let keys: Vec<_> = v.keyed().into_iter().map(|k| k.key).collect();
        assert_eq!(keys, ["frame", "name", "name", "pass", "k"]);
        let names: Vec<_> = v.keyed().into_iter().filter_map(|k| k.string).collect();
        assert_eq!(names, ["a", "b"]);
        let broken = "P(frame: [N(name: \"a\"), N(name: \"b\", pass: X(k: ))])";
        let e = parse(broken).unwrap_err();
        let seen: Vec<_> = e.keyed.iter().filter_map(|k| k.string.clone()).collect();
        assert_eq!(seen, ["a", "b"]);
        assert!(e.keyed.iter().all(|k| k.key_span.start < e.at));
    }

    #[test]
    fn a_number_followed_by_a_wide_character_is_read_by_characters() {
        // Found by the pipeline_ron fuzz target: `1ݽ` once split the two-byte character.
        for text in ["(a: 1\u{77d})", "(a: 2.5\u{e9}x, b: 1)"] {
            let v = parse(text).expect("reads");
            assert_eq!(v.span, 0..text.len(), "{text}");
        }
        assert!(parse("(a: 1\u{77d} 2)").is_err());
        assert!(parse("[1\u{1f600}]").is_err());
    }

    #[test]
    fn strings_and_chars() {
        let v = parse(r##"(a: "q\"x", b: r#"raw"#, c: 'y', d: -1.5e3)"##).unwrap();
        assert_eq!(v.field("a").unwrap().value.as_str(), Some("q\"x"));
        assert_eq!(v.field("b").unwrap().value.as_str(), Some("raw"));
        assert_eq!(v.field("c").unwrap().value.kind, Kind::Atom);
    }
}

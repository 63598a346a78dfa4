//! A small parser for the YAML subset camera files use.
//!
//! OpenCV's FileStorage writes a `%YAML:1.0` directive (not valid YAML 1.2: the colon) and
//! `!!opencv-matrix` tags, which general YAML crates reject or need custom handling for; ROS
//! camera_info files are plain block YAML. This parser reads both: block mappings and block
//! sequences by indentation, flow sequences and mappings (`[...]`, `{...}`, possibly spanning
//! lines), plain and quoted scalars, tags (kept, not interpreted), comments, directives and
//! document markers. Anchors, aliases, block scalars (`|`, `>`) and multi-document files are
//! rejected with an error naming the line.

/// A parsed value.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Value {
    /// An empty value (`key:` with nothing under it).
    Null,
    /// A scalar, as written (quotes removed, escapes resolved).
    Scalar {
        /// The text.
        text: String,
        /// Whether it was quoted (then it is always a string).
        quoted: bool,
    },
    /// A sequence.
    Seq(Vec<Node>),
    /// A mapping, in file order.
    Map(Vec<(String, Node)>),
}

/// A value with its tag and 1-based line.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Node {
    pub value: Value,
    pub tag: Option<String>,
    pub line: usize,
}

/// A syntax error: line and message.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SyntaxError {
    pub line: usize,
    pub message: String,
}

/// A parsed document: the root node and whether a `%YAML` directive was present.
#[derive(Debug)]
pub(crate) struct Document {
    pub root: Node,
    pub yaml_directive: Option<String>,
}

#[derive(Debug, Clone)]
struct Line {
    indent: usize,
    text: String,
    number: usize,
}

fn err<T>(line: usize, message: impl Into<String>) -> Result<T, SyntaxError> {
    Err(SyntaxError { line, message: message.into() })
}

/// Parses a document.
pub(crate) fn parse(text: &str) -> Result<Document, SyntaxError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = Vec::new();
    let mut yaml_directive = None;
    let mut in_body = false;
    for (i, raw) in text.lines().enumerate() {
        let number = i + 1;
        let stripped = strip_comment(raw);
        let trimmed_end = stripped.trim_end();
        if trimmed_end.trim().is_empty() {
            continue;
        }
        if !in_body && trimmed_end.starts_with('%') {
            if trimmed_end.starts_with("%YAML") {
                yaml_directive = Some(trimmed_end.to_owned());
            }
            continue;
        }
        if trimmed_end == "---" || trimmed_end.starts_with("--- ") {
            if in_body && !lines.is_empty() {
                return err(number, "a second YAML document: camera files hold one");
            }
            in_body = true;
            let rest = trimmed_end[3..].trim();
            if !rest.is_empty() && !rest.starts_with('!') {
                return err(number, "content after `---` is not supported");
            }
            continue;
        }
        if trimmed_end == "..." {
            break;
        }
        in_body = true;
        let indent_str: &str = &trimmed_end[..trimmed_end.len() - trimmed_end.trim_start().len()];
        if indent_str.contains('\t') {
            return err(number, "tab in indentation");
        }
        lines.push(Line {
            indent: indent_str.len(),
            text: trimmed_end.trim_start().to_owned(),
            number,
        });
    }
    if lines.is_empty() {
        return err(1, "empty document: expected a mapping of fields");
    }
    let mut parser = Parser { lines, pos: 0 };
    let first_indent = parser.lines[0].indent;
    let root = parser.block(first_indent)?;
    if parser.pos < parser.lines.len() {
        let l = &parser.lines[parser.pos];
        return err(l.number, format!("unexpected content `{}` (check the indentation)", l.text));
    }
    Ok(Document { root, yaml_directive })
}

/// Removes a comment: `#` at the start or after whitespace, outside quotes.
fn strip_comment(line: &str) -> &str {
    let bytes = line.as_bytes();
    let mut quote: Option<u8> = None;
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        match quote {
            Some(q) => {
                if q == b'"' && c == b'\\' {
                    i += 1;
                } else if c == q {
                    quote = None;
                }
            }
            None => {
                if c == b'"' || c == b'\'' {
                    // A quote opens a quoted scalar only at the start of a token.
                    if i == 0 || matches!(bytes[i - 1], b' ' | b'[' | b'{' | b',' | b':' | b'-') {
                        quote = Some(c);
                    }
                } else if c == b'#' && (i == 0 || bytes[i - 1] == b' ' || bytes[i - 1] == b'\t') {
                    return &line[..i];
                }
            }
        }
        i += 1;
    }
    line
}

fn is_seq_item(text: &str) -> bool {
    text == "-" || text.starts_with("- ")
}

/// Position of the `:` separating a key from its value (followed by a space or the end of the
/// line), outside quotes and brackets; `None` when the text is not `key: value`.
fn key_colon(text: &str) -> Option<usize> {
    let bytes = text.as_bytes();
    if matches!(bytes.first(), Some(b'[' | b'{')) {
        return None;
    }
    let mut i = 0;
    if matches!(bytes.first(), Some(b'"' | b'\'')) {
        let q = bytes[0];
        i = 1;
        while i < bytes.len() {
            if q == b'"' && bytes[i] == b'\\' {
                i += 2;
                continue;
            }
            if bytes[i] == q {
                if q == b'\'' && bytes.get(i + 1) == Some(&b'\'') {
                    i += 2;
                    continue;
                }
                break;
            }
            i += 1;
        }
        i += 1;
    }
    while i < bytes.len() {
        if bytes[i] == b':' && (i + 1 == bytes.len() || bytes[i + 1] == b' ') {
            return Some(i);
        }
        i += 1;
    }
    None
}

/// Splits a leading tag (`!!opencv-matrix`, `!<...>`) from a value's text.
fn split_tag(rest: &str) -> (Option<String>, &str) {
    if let Some(stripped) = rest.strip_prefix('!') {
        if stripped.starts_with('<')
            && let Some(end) = rest.find('>')
        {
            return (Some(rest[..=end].to_owned()), rest[end + 1..].trim_start());
        }
        let end = rest.find(' ').unwrap_or(rest.len());
        (Some(rest[..end].to_owned()), rest[end..].trim_start())
    } else {
        (None, rest)
    }
}

struct Parser {
    lines: Vec<Line>,
    pos: usize,
}

impl Parser {
    /// A block node (mapping or sequence) whose first line is at `indent`.
    fn block(&mut self, indent: usize) -> Result<Node, SyntaxError> {
        if is_seq_item(&self.lines[self.pos].text) {
            self.sequence(indent)
        } else {
            self.mapping(indent)
        }
    }

    fn mapping(&mut self, indent: usize) -> Result<Node, SyntaxError> {
        let line0 = self.lines[self.pos].number;
        let mut entries: Vec<(String, Node)> = Vec::new();
        while self.pos < self.lines.len() {
            let line = self.lines[self.pos].clone();
            if line.indent < indent {
                break;
            }
            if line.indent > indent {
                return err(line.number, format!("unexpected indentation before `{}`", line.text));
            }
            if is_seq_item(&line.text) {
                return err(line.number, "a sequence item where a `key: value` field was expected");
            }
            let Some(colon) = key_colon(&line.text) else {
                return err(line.number, format!("expected `key: value`, found `{}`", line.text));
            };
            let key = unquote_key(line.text[..colon].trim(), line.number)?;
            if entries.iter().any(|(k, _)| *k == key) {
                return err(line.number, format!("duplicate key `{key}`"));
            }
            let rest = line.text[colon + 1..].trim();
            let (tag, rest) = split_tag(rest);
            self.pos += 1;
            let mut node = if rest.is_empty() {
                match self.lines.get(self.pos) {
                    Some(next)
                        if next.indent > indent
                            || (next.indent == indent && is_seq_item(&next.text)) =>
                    {
                        let child_indent = next.indent;
                        self.block(child_indent)?
                    }
                    _ => Node { value: Value::Null, tag: None, line: line.number },
                }
            } else {
                self.inline_value(rest, line.number)?
            };
            if tag.is_some() {
                node.tag = tag;
            }
            entries.push((key, node));
        }
        Ok(Node { value: Value::Map(entries), tag: None, line: line0 })
    }

    fn sequence(&mut self, indent: usize) -> Result<Node, SyntaxError> {
        let line0 = self.lines[self.pos].number;
        let mut items = Vec::new();
        while self.pos < self.lines.len() {
            let line = self.lines[self.pos].clone();
            if line.indent < indent || (line.indent == indent && !is_seq_item(&line.text)) {
                break;
            }
            if line.indent > indent {
                return err(line.number, format!("unexpected indentation before `{}`", line.text));
            }
            let rest = line.text[1..].trim_start();
            let offset = line.text.len() - rest.len();
            if rest.is_empty() {
                self.pos += 1;
                match self.lines.get(self.pos) {
                    Some(next) if next.indent > indent => {
                        let child_indent = next.indent;
                        items.push(self.block(child_indent)?);
                    }
                    _ => items.push(Node { value: Value::Null, tag: None, line: line.number }),
                }
            } else if key_colon(rest).is_some() || is_seq_item(rest) {
                // `- key: value` (a mapping item) or `- - x`: re-read the rest as a block at
                // its own column.
                self.lines[self.pos] =
                    Line { indent: indent + offset, text: rest.to_owned(), number: line.number };
                items.push(self.block(indent + offset)?);
            } else {
                let (tag, rest) = split_tag(rest);
                self.pos += 1;
                let mut node = self.inline_value(rest, line.number)?;
                if tag.is_some() {
                    node.tag = tag;
                }
                items.push(node);
            }
        }
        Ok(Node { value: Value::Seq(items), tag: None, line: line0 })
    }

    /// A value written after `key:` or `- `: flow collection (possibly continued on the next
    /// lines) or scalar. Advances past any continuation lines.
    fn inline_value(&mut self, rest: &str, number: usize) -> Result<Node, SyntaxError> {
        if rest.starts_with('[') || rest.starts_with('{') {
            let mut text = rest.to_owned();
            while !flow_closed(&text) {
                let Some(next) = self.lines.get(self.pos) else {
                    return err(number, "unclosed flow collection (missing `]` or `}`)");
                };
                text.push(' ');
                text.push_str(&next.text);
                self.pos += 1;
            }
            let chars: Vec<char> = text.chars().collect();
            let mut flow = Flow { chars: &chars, i: 0, line: number };
            let node = flow.value()?;
            flow.skip_ws();
            if flow.i < chars.len() {
                return err(
                    number,
                    format!(
                        "unexpected `{}` after a flow collection",
                        &text[byte_index(&text, flow.i)..]
                    ),
                );
            }
            Ok(node)
        } else if rest.starts_with('|') || rest.starts_with('>') {
            err(number, "block scalars (`|`, `>`) are not supported")
        } else if rest.starts_with('&') || rest.starts_with('*') {
            err(number, "anchors and aliases are not supported")
        } else if rest.starts_with('"') || rest.starts_with('\'') {
            let chars: Vec<char> = rest.chars().collect();
            let mut flow = Flow { chars: &chars, i: 0, line: number };
            let text = flow.quoted()?;
            flow.skip_ws();
            if flow.i < chars.len() {
                return err(number, "unexpected text after a quoted string");
            }
            Ok(Node { value: Value::Scalar { text, quoted: true }, tag: None, line: number })
        } else {
            Ok(Node {
                value: Value::Scalar { text: rest.to_owned(), quoted: false },
                tag: None,
                line: number,
            })
        }
    }
}

fn byte_index(s: &str, char_index: usize) -> usize {
    s.char_indices().nth(char_index).map_or(s.len(), |(b, _)| b)
}

fn unquote_key(key: &str, line: usize) -> Result<String, SyntaxError> {
    if key.starts_with('"') || key.starts_with('\'') {
        let chars: Vec<char> = key.chars().collect();
        let mut flow = Flow { chars: &chars, i: 0, line };
        flow.quoted()
    } else if key.is_empty() {
        err(line, "empty key")
    } else {
        Ok(key.to_owned())
    }
}

/// Whether the brackets of a flow collection's text are balanced (outside quotes).
fn flow_closed(text: &str) -> bool {
    let mut depth = 0i32;
    let mut quote: Option<char> = None;
    let mut escaped = false;
    for c in text.chars() {
        if let Some(q) = quote {
            if escaped {
                escaped = false;
            } else if q == '"' && c == '\\' {
                escaped = true;
            } else if c == q {
                quote = None;
            }
            continue;
        }
        match c {
            '"' | '\'' => quote = Some(c),
            '[' | '{' => depth += 1,
            ']' | '}' => depth -= 1,
            _ => {}
        }
    }
    depth <= 0 && quote.is_none()
}

struct Flow<'a> {
    chars: &'a [char],
    i: usize,
    line: usize,
}

impl Flow<'_> {
    fn skip_ws(&mut self) {
        while self.i < self.chars.len() && self.chars[self.i].is_whitespace() {
            self.i += 1;
        }
    }

    fn peek(&self) -> Option<char> {
        self.chars.get(self.i).copied()
    }

    fn value(&mut self) -> Result<Node, SyntaxError> {
        self.skip_ws();
        let mut tag = None;
        if self.peek() == Some('!') {
            let start = self.i;
            while self.i < self.chars.len() && !self.chars[self.i].is_whitespace() {
                self.i += 1;
            }
            tag = Some(self.chars[start..self.i].iter().collect());
            self.skip_ws();
        }
        let value = match self.peek() {
            Some('[') => {
                self.i += 1;
                let mut items = Vec::new();
                loop {
                    self.skip_ws();
                    if self.peek() == Some(']') {
                        self.i += 1;
                        break;
                    }
                    items.push(self.value()?);
                    self.skip_ws();
                    match self.peek() {
                        Some(',') => self.i += 1,
                        Some(']') => {
                            self.i += 1;
                            break;
                        }
                        _ => return err(self.line, "expected `,` or `]` in a flow sequence"),
                    }
                }
                Value::Seq(items)
            }
            Some('{') => {
                self.i += 1;
                let mut entries: Vec<(String, Node)> = Vec::new();
                loop {
                    self.skip_ws();
                    if self.peek() == Some('}') {
                        self.i += 1;
                        break;
                    }
                    let key = if matches!(self.peek(), Some('"' | '\'')) {
                        self.quoted()?
                    } else {
                        self.plain(true).trim().to_owned()
                    };
                    self.skip_ws();
                    if self.peek() != Some(':') {
                        return err(
                            self.line,
                            format!("expected `:` after key `{key}` in a flow mapping"),
                        );
                    }
                    self.i += 1;
                    let v = self.value()?;
                    if entries.iter().any(|(k, _)| *k == key) {
                        return err(self.line, format!("duplicate key `{key}`"));
                    }
                    entries.push((key, v));
                    self.skip_ws();
                    match self.peek() {
                        Some(',') => self.i += 1,
                        Some('}') => {
                            self.i += 1;
                            break;
                        }
                        _ => return err(self.line, "expected `,` or `}` in a flow mapping"),
                    }
                }
                Value::Map(entries)
            }
            Some('"' | '\'') => Value::Scalar { text: self.quoted()?, quoted: true },
            _ => {
                let text = self.plain(false).trim().to_owned();
                if text.is_empty() {
                    return err(self.line, "empty value in a flow collection");
                }
                Value::Scalar { text, quoted: false }
            }
        };
        Ok(Node { value, tag, line: self.line })
    }

    /// A plain scalar inside a flow collection: up to `,`, `]`, `}` (and `:` for keys).
    fn plain(&mut self, key: bool) -> String {
        let start = self.i;
        while let Some(c) = self.peek() {
            if matches!(c, ',' | ']' | '}' | '[' | '{') || (key && c == ':') {
                break;
            }
            self.i += 1;
        }
        self.chars[start..self.i].iter().collect()
    }

    fn quoted(&mut self) -> Result<String, SyntaxError> {
        let q = self.chars[self.i];
        self.i += 1;
        let mut out = String::new();
        loop {
            let Some(c) = self.peek() else {
                return err(self.line, "unterminated quoted string");
            };
            self.i += 1;
            if c == q {
                if q == '\'' && self.peek() == Some('\'') {
                    out.push('\'');
                    self.i += 1;
                    continue;
                }
                return Ok(out);
            }
            if q == '"' && c == '\\' {
                let Some(e) = self.peek() else {
                    return err(self.line, "unterminated escape");
                };
                self.i += 1;
                match e {
                    'n' => out.push('\n'),
                    't' => out.push('\t'),
                    'r' => out.push('\r'),
                    '0' => out.push('\0'),
                    '"' | '\\' | '/' | '\'' | ' ' => out.push(e),
                    'x' => {
                        let hex: String =
                            self.chars.get(self.i..self.i + 2).unwrap_or(&[]).iter().collect();
                        let Ok(code) = u8::from_str_radix(&hex, 16) else {
                            return err(self.line, format!("bad escape `\\x{hex}`"));
                        };
                        self.i += 2;
                        out.push(char::from(code));
                    }
                    _ => return err(self.line, format!("unsupported escape `\\{e}`")),
                }
                continue;
            }
            out.push(c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(node: &Node) -> &[(String, Node)] {
        match &node.value {
            Value::Map(m) => m,
            v => panic!("not a map: {v:?}"),
        }
    }

    fn scalar(node: &Node) -> &str {
        match &node.value {
            Value::Scalar { text, .. } => text,
            v => panic!("not a scalar: {v:?}"),
        }
    }

    #[test]
    fn opencv_layout() {
        let doc = parse(
            "%YAML:1.0\n---\nwidth: 640 # a comment\nK: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0.,\n       3e+02, 0., 1., 2., 0., 0., 1. ]\nname: \"a # b\"\n",
        )
        .unwrap();
        assert_eq!(doc.yaml_directive.as_deref(), Some("%YAML:1.0"));
        let m = map(&doc.root);
        assert_eq!(m[0].0, "width");
        assert_eq!(scalar(&m[0].1), "640");
        assert_eq!(m[1].1.tag.as_deref(), Some("!!opencv-matrix"));
        let k = map(&m[1].1);
        assert_eq!(k.len(), 4);
        let Value::Seq(data) = &k[3].1.value else { panic!() };
        assert_eq!(data.len(), 9);
        assert_eq!(scalar(&data[2]), "3e+02");
        assert_eq!(scalar(&m[2].1), "a # b");
    }

    #[test]
    fn block_sequences_and_flow_maps() {
        let doc = parse("images:\n  - a.jpg\n  - \"b c.jpg\"\nlist:\n- {x: 1, y: [2, 3]}\n- k: v\n  l: w\nlast: 1\n").unwrap();
        let m = map(&doc.root);
        let Value::Seq(images) = &m[0].1.value else { panic!() };
        assert_eq!(scalar(&images[1]), "b c.jpg");
        let Value::Seq(list) = &m[1].1.value else { panic!() };
        assert_eq!(map(&list[0])[1].0, "y");
        assert_eq!(map(&list[1]).len(), 2);
        assert_eq!(scalar(&m[2].1), "1");
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse("a: 1\n  b: 2\n").unwrap_err();
        assert_eq!(e.line, 2);
        let e = parse("a: [1, 2\nb: 3\n").unwrap_err();
        assert_eq!(e.line, 1, "{e:?}");
        let e = parse("a: 1\na: 2\n").unwrap_err();
        assert_eq!(e.line, 2);
        let e = parse("a: 1\njunk\n").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(parse("# only a comment\n").is_err());
        assert!(parse("a: |\n  text\n").is_err());
    }
}

//! Locating problems: byte offsets into the graph text become file:line:column
//! diagnostics, and ron's errors name their field.

use crate::error::Diagnostic;

/// The graph text and the name it is reported under.
pub(crate) struct Src<'a> {
    pub file: &'a str,
    pub text: &'a str,
    /// Byte offset of each line's start, found once: locating a diagnostic
    /// is then a binary search, not a scan of the text before it (100 000
    /// diagnostics in a large graph made validation quadratic).
    line_starts: std::cell::OnceCell<Vec<usize>>,
}

impl<'a> Src<'a> {
    pub fn new(file: &'a str, text: &'a str) -> Self {
        Src { file, text, line_starts: std::cell::OnceCell::new() }
    }
    /// Offset of `s` in the graph text; `s` borrows from it (a `RawValue`),
    /// so its pointer says where it is. 0 for text from elsewhere.
    pub fn offset_of(&self, s: &str) -> usize {
        let base = self.text.as_ptr() as usize;
        let p = s.as_ptr() as usize;
        if p >= base && p <= base + self.text.len() {
            p - base
        } else {
            0
        }
    }
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let starts = self.line_starts.get_or_init(|| std::iter::once(0).chain(self.text.match_indices('\n').map(|(i, _)| i + 1)).collect());
        // The last line start at or before `offset`.
        let line = starts.partition_point(|&s| s <= offset);
        let start = starts[line - 1];
        let col = self.text.get(start..offset).map_or(offset - start, |t| t.chars().count()) + 1;
        (line, col)
    }
    pub fn diag(&self, offset: usize, node: Option<&str>, field: Option<&str>, message: impl Into<String>) -> Diagnostic {
        let (line, col) = self.line_col(offset);
        Diagnostic {
            file: self.file.to_string(),
            line,
            col,
            node: node.map(str::to_string),
            field: field.map(str::to_string),
            message: message.into(),
        }
    }
    /// A diagnostic from a ron error whose span is relative to `within`.
    pub fn ron_diag(&self, within: &str, e: &ron::error::SpannedError, node: Option<&str>) -> Diagnostic {
        let base = self.offset_of(within);
        let off = base + offset_in(within, e.span.start.line, e.span.start.col);
        let msg = e.code.to_string();
        // The field the error falls in, when the message does not name one ("Expected float").
        let field = field_of_ron_error(&msg).or_else(|| super::ron_text::field_at(within, off - base));
        self.diag(off, node, field.as_deref(), super::suggest::user_words(&msg) + &super::suggest::ron_hint(&msg))
    }
}

/// A diagnostic with no place in the file: a `--set` assignment is its location.
pub(crate) fn set_diag(path: &str, value: &str, node: Option<&str>, field: Option<&str>, message: impl Into<String>) -> Diagnostic {
    Diagnostic { file: format!("--set {path}={value}"), line: 0, col: 0, node: node.map(str::to_string), field: field.map(str::to_string), message: message.into() }
}

/// The byte offset of 1-based `line`:`col` (in characters) in `text`.
pub(crate) fn offset_in(text: &str, line: usize, col: usize) -> usize {
    let mut off = 0;
    for (i, l) in text.split_inclusive('\n').enumerate() {
        if i + 1 == line {
            let chars: usize = l.chars().take(col.saturating_sub(1)).map(char::len_utf8).sum();
            return off + chars;
        }
        off += l.len();
    }
    off.min(text.len())
}

pub(crate) fn field_of_ron_error(msg: &str) -> Option<String> {
    // serde's messages name fields in backquotes: "unknown field `x`", "missing field `x`".
    for key in ["unknown field `", "missing field `", "Unexpected missing field named `", "field `"] {
        if let Some(i) = msg.find(key) {
            let rest = &msg[i + key.len()..];
            return rest.find('`').map(|j| rest[..j].to_string());
        }
    }
    for key in ["Unexpected field named `", "No field named `"] {
        if let Some(i) = msg.find(key) {
            let rest = &msg[i + key.len()..];
            return rest.find('`').map(|j| rest[..j].to_string());
        }
    }
    None
}

/// The RON dialect of graph files: `Some(…)` may be left out.
pub(crate) fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

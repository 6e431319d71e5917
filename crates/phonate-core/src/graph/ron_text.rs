//! Reading RON struct bodies as text: where each top-level field of a node's
//! `{"kind": ( … )}` starts and ends, so `--set` can replace a field and a
//! problem can point at the field it is about.

/// One field of a RON struct body: its name, where the field starts, where
/// its value starts (after the colon) and where it ends.
type FieldSpan = (String, usize, usize, usize);

/// Byte ranges of the top-level `name: value` fields of a RON struct body
/// `( … )` starting at `open` (the index of `(`), and the index of the
/// closing `)`. Skips strings and comments.
pub(crate) fn struct_fields(text: &str, open: usize) -> Option<(Vec<FieldSpan>, usize)> {
    let b = text.as_bytes();
    let mut i = open + 1;
    let mut depth = 0i32;
    let mut fields = Vec::new();
    let mut item_start = i;
    loop {
        if i >= b.len() {
            return None;
        }
        match b[i] {
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    if b[i] == b'\\' {
                        i += 1;
                    }
                    i += 1;
                }
            }
            b'/' if i + 1 < b.len() && b[i + 1] == b'/' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if i + 1 < b.len() && b[i + 1] == b'*' => {
                i += 2;
                while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                    i += 1;
                }
                i += 1;
            }
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' if depth > 0 => depth -= 1,
            b',' | b')' if depth == 0 => {
                let item = &text[item_start..i];
                if let Some(colon) = top_level_colon(item) {
                    let name = strip_comments(&item[..colon]).trim().to_string();
                    if !name.is_empty() {
                        fields.push((name, item_start, item_start + colon + 1, i));
                    }
                }
                if b[i] == b')' {
                    return Some((fields, i));
                }
                item_start = i + 1;
            }
            _ => {}
        }
        i += 1;
    }
}

fn strip_comments(s: &str) -> String {
    s.lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join(" ")
}

fn top_level_colon(item: &str) -> Option<usize> {
    let b = item.as_bytes();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'/' if i + 1 < b.len() && b[i + 1] == b'/' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b':' => return Some(i),
            b'"' | b'(' | b'[' | b'{' => return None,
            _ => {}
        }
        i += 1;
    }
    None
}

/// The `(` that opens the fields of `{"tag": (…)}` or `{"tag": Name(…)}`.
pub(crate) fn body_open(kind_text: &str) -> Option<usize> {
    let b = kind_text.as_bytes();
    let mut i = 0;
    let mut in_str = false;
    let mut seen_colon = false;
    while i < b.len() {
        let ch = b[i];
        if in_str {
            if ch == b'\\' {
                i += 1;
            } else if ch == b'"' {
                in_str = false;
            }
        } else if ch == b'"' {
            in_str = true;
        } else if ch == b':' {
            seen_colon = true;
        } else if ch == b'(' && seen_colon {
            return Some(i);
        }
        i += 1;
    }
    None
}

/// The top-level field of a node's RON text whose `name: value` holds the byte `at`.
pub(crate) fn field_at(kind_text: &str, at: usize) -> Option<String> {
    let open = body_open(kind_text)?;
    let (fields, _) = struct_fields(kind_text, open)?;
    fields.into_iter().find(|f| f.1 <= at && at <= f.3).map(|f| f.0)
}

/// Offset (within `kind_text`) of the field named `field`, for diagnostics.
pub fn field_offset(kind_text: &str, field: &str) -> Option<usize> {
    let open = body_open(kind_text)?;
    let (fields, _) = struct_fields(kind_text, open)?;
    fields.iter().find(|f| f.0 == field).map(|f| {
        let item = &kind_text[f.1..f.2];
        f.1 + item.find(field).unwrap_or(0)
    })
}


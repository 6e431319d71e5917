//! "Did you mean": the closest known name to a misspelled one (node kinds,
//! fields, node names, ports, outputs), by Levenshtein distance over
//! characters, case folded. Only a clear best within reach is offered.

/// The edit distance (insertions, deletions, substitutions) between `a` and `b`.
pub(crate) fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// How far a candidate may be from `found`: 2 edits, or a third of its
/// length for long names, but never half of a short one.
fn reach(found: &str) -> usize {
    let n = found.chars().count();
    (n / 3).max(2).min((n / 2).max(1))
}

/// The one candidate nearest to `found` within reach, if exactly one is nearest.
pub(crate) fn closest<'c>(found: &str, candidates: impl IntoIterator<Item = &'c str>) -> Option<&'c str> {
    let f = found.to_lowercase();
    let mut best: Option<(usize, &str)> = None;
    let mut tie = false;
    for c in candidates {
        if c == found {
            continue;
        }
        let d = levenshtein(&f, &c.to_lowercase());
        match best {
            Some((bd, bc)) if d == bd && bc != c => tie = true,
            Some((bd, _)) if d >= bd => {}
            _ => {
                best = Some((d, c));
                tie = false;
            }
        }
    }
    best.filter(|(d, _)| !tie && *d <= reach(found)).map(|(_, c)| c)
}

/// `; did you mean `X`?` for the nearest candidate, or nothing.
pub(crate) fn hint<'c>(found: &str, candidates: impl IntoIterator<Item = &'c str>) -> String {
    closest(found, candidates).map_or_else(String::new, |c| format!("; did you mean `{c}`?"))
}

/// The hint for a ron or serde message that names an unknown field or enum
/// variant (a misspelled field in a node's body, a waveform), or nothing. The
/// message is read, not the error's variant: a spec behind a trait object
/// reaches here as text.
pub(crate) fn ron_hint(message: &str) -> String {
    let starts = ["Unexpected field named `", "Unexpected enum variant named `", "Unexpected variant named `", "unknown field `", "unknown variant `"];
    let Some(rest) = starts.iter().find_map(|k| message.find(k).map(|i| &message[i + k.len()..])) else { return String::new() };
    let Some(end) = rest.find('`') else { return String::new() };
    let found = &rest[..end];
    let Some(e) = rest.find("expected") else { return String::new() };
    // Backquoted names after "expected": every other piece of a split on '`'.
    let candidates = rest[e..].split('`').skip(1).step_by(2);
    hint(found, candidates)
}

/// The user's words for a ron or serde message: the node kind's tag for
/// the Rust type behind it (`PressureSourceSpec` is `pressure_source`),
/// no other Rust type names, and no advice meant for developers (ron's
/// `recursion_limit`, raw identifiers). Variant names (`Impulse`) stay: the
/// user writes them.
pub(crate) fn user_words(message: &str) -> String {
    if message.contains("recursion limit") {
        return "nested too deeply: a graph needs a few levels of `(`, `[` and `{`, and the loader stops at 128".to_string();
    }
    if let Some(rest) = message.strip_prefix("Found invalid std identifier \"") {
        let found = rest.split('"').next().unwrap_or_default();
        return format!("expected a name here (such as a variant, `Impulse(…)`), found `{found}`");
    }
    let mut out = message.replace("Unexpected missing field named", "missing field").replace("Expected float", "Expected a number").replace("Expected integer", "Expected a whole number");
    // Each phrase that names a Rust type (" for struct `T`", " in enum `T`",
    // " in `T`", "struct `T`"): a spec type becomes its kind's tag, any other
    // type is dropped. A lower-case name is the user's (a field, a tag).
    for (lead, keep) in [(" for struct `", " for"), (" in enum `", ""), (" in `", " in"), ("struct `", "")] {
        let mut from = 0;
        while let Some(i) = out[from..].find(lead).map(|i| i + from) {
            let start = i + lead.len();
            let Some(len) = out[start..].find('`') else { break };
            let ty = out[start..start + len].to_string();
            from = start;
            if !ty.starts_with(|c: char| c.is_ascii_uppercase()) {
                continue;
            }
            let word = match (kind_of_type(&ty), keep) {
                (Some(tag), "") => format!("`{tag}`"),
                (Some(tag), k) => format!("{k} `{tag}`"),
                (None, _) => String::new(),
            };
            out.replace_range(i..start + len + 1, &word);
            from = i + word.len();
        }
    }
    out
}

/// The registered kind whose spec type is `ty` (`TwoMassSpec` → `two_mass`), by the naming rule of the node crates.
fn kind_of_type(ty: &str) -> Option<&'static str> {
    let base = ty.strip_suffix("Spec")?;
    let mut snake = String::new();
    for (i, c) in base.chars().enumerate() {
        if c.is_ascii_uppercase() && i > 0 {
            snake.push('_');
        }
        snake.push(c.to_ascii_lowercase());
    }
    crate::params::registered().into_iter().find(|k| k.kind == snake).map(|k| k.kind)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_measuring_edit_distance_expect_levenshtein() {
        assert_eq!(levenshtein("kitten", "sitting"), 3);
        assert_eq!(levenshtein("", "abc"), 3);
        assert_eq!(levenshtein("flanagan_radation", "flanagan_radiation"), 1);
        assert_eq!(levenshtein("same", "same"), 0);
    }

    #[test]
    fn when_a_name_is_near_one_candidate_expect_it_and_otherwise_nothing() {
        assert_eq!(closest("trcat", ["glottis", "tract", "lips"]), Some("tract"));
        assert_eq!(closest("Lips", ["glottis", "tract", "lips"]), Some("lips"));
        assert_eq!(closest("section_length", ["areas_cm2", "section_length_cm"]), Some("section_length_cm"));
        assert_eq!(closest("zzzzzz", ["glottis", "tract", "lips"]), None);
        assert_eq!(closest("in", ["in", "out"]), None, "nothing but itself is near");
        assert_eq!(closest("t2", ["t1", "t3"]), None, "a tie offers nothing");
        assert_eq!(hint("ot", ["in", "out"]), "; did you mean `out`?");
        let m = "Unexpected field named `mic_distanse_cm` in `S`, expected either `area_cm2` or `mic_distance_cm` instead";
        assert_eq!(ron_hint(m), "; did you mean `mic_distance_cm`?");
        assert_eq!(ron_hint("unknown variant `Impuls`, expected one of `Impulse`, `PulseTrain`"), "; did you mean `Impulse`?");
        assert_eq!(ron_hint("Expected float"), "");
    }

    /// ron's own texts (ron 0.10) and the rewording a user sees.
    #[test]
    fn when_a_message_names_rust_types_expect_the_users_words() {
        assert_eq!(user_words("Expected opening `(` for struct `NoSuchTypeSpec`"), "Expected opening `(`");
        assert_eq!(user_words("Unexpected missing field named `x` in `Wall`"), "missing field `x`");
        assert_eq!(user_words("Expected float"), "Expected a number");
        assert!(user_words("Exceeded recursion limit, try increasing `ron::Options::recursion_limit` and using `serde_stacker`").starts_with("nested too deeply"));
        assert_eq!(user_words("Found invalid std identifier \"3\", try the raw identifier `r#3` instead"), "expected a name here (such as a variant, `Impulse(…)`), found `3`");
        assert_eq!(user_words("unknown variant `Impuls`, expected one of `Impulse`, `PulseTrain`"), "unknown variant `Impuls`, expected one of `Impulse`, `PulseTrain`");
    }
}

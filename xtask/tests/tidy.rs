//! The repository rules of `cargo xtask tidy` hold.

#[test]
fn when_checking_repository_rules_expect_no_problem() {
    let problems = xtask::tidy::check(&xtask::repo_root());
    assert!(problems.is_empty(), "run `cargo xtask tidy`:\n{}", problems.join("\n"));
}

#[test]
fn when_scanning_sources_expect_this_crate_and_the_graphs_found() {
    let root = xtask::repo_root();
    let sources = xtask::tidy::rust_sources(&root);
    assert!(sources.iter().any(|p| p.ends_with("xtask/src/tidy.rs")));
    assert!(!sources.iter().any(|p| p.components().any(|c| c.as_os_str() == "target")));
    assert!(xtask::tidy::graph_files(&root).iter().any(|p| p.ends_with("graphs/vowel_a_tract.ron")));
}

#[test]
fn when_checking_size_limits_expect_no_violation() {
    // No file in crates/*/src over 700 lines, no function over 120 unless it says why.
    let violations = xtask::tidy::size_limits(&xtask::repo_root());
    let listing: Vec<String> = violations.iter().map(|v| v.to_string()).collect();
    assert!(violations.is_empty(), "run `cargo xtask tidy`:\n{}", listing.join("\n"));
}

#[test]
fn when_scanning_this_repository_expect_its_functions_found() {
    // The scanner is not silently finding nothing: fit_ribbon is one screen of code.
    let text = std::fs::read_to_string(xtask::repo_root().join("crates/phonate-glottogram/src/fit/mod.rs")).unwrap();
    let spans = xtask::tidy::functions(&text);
    let f = spans.iter().find(|f| f.name == "fit_ribbon").expect("fit_ribbon found");
    assert!((50..=xtask::tidy::MAX_FN_LINES).contains(&f.lines()), "{f:?}");
}

/// A function `name` whose body is `body_lines` lines of `x += 1;`, with `head`
/// above the signature and `first` as the body's first line.
fn synthetic_fn(name: &str, head: &str, first: &str, body_lines: usize) -> String {
    let mut s = format!("{head}fn {name}(x: &mut [u8; 4]) -> u32 {{\n{first}");
    for _ in 0..body_lines {
        s.push_str("    x[0] += 1;\n");
    }
    s.push_str("    0\n}\n");
    s
}

/// `check(source, expected)`: the (name, lines, exempt) of every function found.
fn check(source: &str, expected: &[(&str, usize, bool)]) {
    let found: Vec<(String, usize, bool)> = xtask::tidy::functions(source).into_iter().map(|f| (f.name.clone(), f.lines(), f.one_piece)).collect();
    let expected: Vec<(String, usize, bool)> = expected.iter().map(|&(n, l, e)| (n.to_string(), l, e)).collect();
    assert_eq!(found, expected, "in:\n{source}");
}

#[test]
fn when_function_is_long_expect_it_reported_unless_marked_one_piece() {
    // 1 signature line + 130 body lines + `0` + `}` = 133 lines.
    let long = synthetic_fn("long", "", "", 130);
    check(&long, &[("long", 133, false)]);
    assert_eq!(xtask::tidy::long_functions(&long).len(), 1);
    let short = synthetic_fn("short", "/// Docs.\n", "", 100);
    assert!(xtask::tidy::long_functions(&short).is_empty());

    let inside = synthetic_fn("inside", "", "    // One piece: the stamp order is the pattern order.\n", 130);
    check(&inside, &[("inside", 134, true)]);
    assert!(xtask::tidy::long_functions(&inside).is_empty());
    let above = synthetic_fn("above", "/// Docs.\n// One piece: one pass over the cells.\n#[inline]\n", "", 130);
    check(&above, &[("above", 133, true)]);
    // The marker needs a reason, and must be in the first line of the body or right above it.
    check(&synthetic_fn("bare", "", "    // One piece:\n", 130), &[("bare", 134, false)]);
    check(&synthetic_fn("late", "", "    let y = 1;\n    // One piece: too late.\n", 130), &[("late", 135, false)]);
    check(&format!("// One piece: not adjacent.\n\n{}", synthetic_fn("apart", "", "", 130)), &[("apart", 133, false)]);
}

#[test]
fn when_braces_and_fn_in_literals_and_comments_expect_them_ignored() {
    let src = r####"//! A module with awkward literals.
fn braces() {
    let s = "}}} fn fake() { \" }";
    let c = '{';
    let q = '\'';
    let e = '\\';
    let r = r#"}" fn raw() {"#;
    let b = br"}";
    let bs = b"}";
    // } fn in_comment() {
    /* } /* nested { */ fn in_block() { */
    let _: &'static str = s;
}
fn after<'a>(x: &'a str) -> &'a str {
    'outer: loop {
        break 'outer;
    }
    x
}
trait T {
    fn declared(&self);
    fn defaulted(&self) -> fn(u8) -> u8 {
        |v| v
    }
}
"####;
    check(src, &[("braces", 12, false), ("after", 6, false), ("defaulted", 3, false)]);
}

#[test]
fn when_functions_nest_expect_each_counted() {
    let src = "fn outer() {\n    fn inner() {\n    }\n    inner();\n}\n";
    check(src, &[("outer", 5, false), ("inner", 2, false)]);
}

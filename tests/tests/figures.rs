//! Figures fit for a paper (issue 18): `--format svg` writes text as text, so
//! the figures' text sizes, units, tick labels and legend places are read
//! back from the SVG; `--dpi` scales a PNG's pixels. References: the issue's
//! own criteria (text of at least 14 px, "cm²" not "cm2", "450" not "450.0",
//! a '.' decimal point, legends outside the data) and the PNG header.

use phonate_tests::{cli, graph_path, scratch};

/// One `<text>` of an SVG: x, font size (px) and content.
struct SvgText {
    x: f64,
    font_px: f64,
    text: String,
}

fn attr(tag: &str, name: &str) -> Option<f64> {
    let key = format!(" {name}=\"");
    let i = tag.find(&key)? + key.len();
    tag[i..].split('"').next()?.parse().ok()
}

/// Every `<text …>content</text>` of plotters' SVG.
fn texts(svg: &str) -> Vec<SvgText> {
    svg.split("<text").skip(1).filter_map(|chunk| {
        let (tag, rest) = chunk.split_once('>')?;
        let text = rest.split("</text>").next()?.trim().replace("&amp;", "&").replace("&lt;", "<").replace("&gt;", ">");
        Some(SvgText { x: attr(tag, "x")?, font_px: attr(tag, "font-size")?, text })
    }).collect()
}

/// The largest x of any `<polyline>` point with a coloured stroke (the data
/// curves; axes and grid lines are black or grey).
fn data_right_edge(svg: &str) -> f64 {
    svg.split("<polyline").skip(1).filter(|c| !c.contains("stroke=\"#000000\"") && !c.contains("opacity=\"0.")).filter_map(|c| c.split("points=\"").nth(1)?.split('"').next().map(str::to_string)).flat_map(|pts| pts.split_whitespace().filter_map(|p| p.split(',').next()?.parse::<f64>().ok()).collect::<Vec<_>>()).fold(0.0, f64::max)
}

/// The checks every figure passes; `context` names it in failures.
fn check_text(texts: &[SvgText], context: &str) {
    assert!(!texts.is_empty(), "{context}: no text");
    for t in texts {
        // plotters' SVG font-size is the em size; 14 px is the floor.
        assert!(t.font_px >= 14.0, "{context}: `{}` at {} px", t.text, t.font_px);
        // A raised dot as a decimal point ("50·0"); "R·A" is a product.
        let c: Vec<char> = t.text.chars().collect();
        let raised = c.windows(3).any(|w| w[0].is_ascii_digit() && w[1] == '·' && w[2].is_ascii_digit());
        assert!(!raised, "{context}: raised decimal dot in `{}`", t.text);
        assert!(!t.text.contains("cm2") && !t.text.contains("cm3"), "{context}: `{}` writes a unit without its superscript", t.text);
        // A whole tick of 100 or more never carries ".0" ("450.0").
        let spurious = t.text.strip_suffix(".0").is_some_and(|head| head.len() >= 3 && head.chars().all(|c| c.is_ascii_digit() || c == '−'));
        assert!(!spurious, "{context}: tick label `{}`", t.text);
    }
}

fn run_ok(args: &[&str]) {
    let (code, _, err) = cli(args);
    assert_eq!(code, 0, "{args:?}: {err}");
}

#[test]
fn when_plot_writes_svg_expect_large_text_units_f0_panel_and_colour_scale() {
    let out = scratch("figures-plot-svg");
    run_ok(&["plot", graph_path("two_mass_a.ron").to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.15", "--format", "svg"]);
    assert!(!out.join("voice.png").exists(), "svg only");
    let svg = std::fs::read_to_string(out.join("voice.svg")).unwrap();
    let t = texts(&svg);
    check_text(&t, "voice.svg");
    for label in ["glottal area (cm²)", "glottal flow (cm³/s)", "radiated pressure (dyn/cm²)", "F0 (Hz)", "frequency (Hz)", "dB re max", "spectrum (dB re max)"] {
        assert!(t.iter().any(|x| x.text == label), "voice.svg has no `{label}`");
    }
    // The two edge areas have a legend, drawn right of every data curve.
    let right = data_right_edge(&svg);
    for label in ["A_g1 (lower)", "A_g2 (upper)"] {
        let l = t.iter().find(|x| x.text == label).unwrap_or_else(|| panic!("no legend `{label}`"));
        assert!(l.x > right, "legend `{label}` at x = {} inside the data (right edge {right})", l.x);
    }
}

#[test]
fn when_plot_is_given_dpi_expect_the_png_scaled_by_it() {
    let size = |dir: &std::path::Path| {
        let png = std::fs::read(dir.join("voice.png")).unwrap();
        // IHDR: width and height, big-endian, at bytes 16..24.
        (u32::from_be_bytes(png[16..20].try_into().unwrap()), u32::from_be_bytes(png[20..24].try_into().unwrap()))
    };
    let (a, b) = (scratch("figures-dpi-100"), scratch("figures-dpi-250"));
    let graph = graph_path("two_mass_a.ron");
    run_ok(&["plot", graph.to_str().unwrap(), "--out", a.to_str().unwrap(), "--duration-s", "0.1"]);
    run_ok(&["plot", graph.to_str().unwrap(), "--out", b.to_str().unwrap(), "--duration-s", "0.1", "--dpi", "250"]);
    // The default is 1000 × 1550 px at 100 dpi (six panels with the
    // long-term spectrum); 250 dpi is 2.5 times each side.
    assert_eq!(size(&a), (1000, 1550));
    assert_eq!(size(&b), (2500, 3875));
}

#[test]
fn when_compare_writes_svg_expect_the_transfer_function_named_and_legends_outside() {
    let out = scratch("figures-compare-svg");
    let (a, b) = (graph_path("vowel_a_flanagan.ron"), graph_path("vowel_a_stevens.ron"));
    run_ok(&["compare", a.to_str().unwrap(), b.to_str().unwrap(), "--out", out.to_str().unwrap(), "--f-max-hz", "3000", "--df-hz", "5", "--format", "svg"]);
    let svg = std::fs::read_to_string(out.join("compare.svg")).unwrap();
    let t = texts(&svg);
    check_text(&t, "compare.svg");
    assert!(t.iter().any(|x| x.text.contains("H = lip volume velocity / glottal volume velocity")), "title does not name H");
    let right = data_right_edge(&svg);
    for label in ["vowel_a_flanagan", "vowel_a_stevens"] {
        let l = t.iter().find(|x| x.text == label).unwrap_or_else(|| panic!("no legend `{label}`"));
        assert!(l.x > right, "legend `{label}` at x = {} inside the data (right edge {right})", l.x);
    }
    // The radiation panel honours --f-max-hz: no frequency tick above 3000 Hz.
    let ticks: Vec<f64> = t.iter().filter_map(|x| x.text.parse::<f64>().ok()).collect();
    assert!(ticks.iter().all(|&f| f <= 3000.0), "{ticks:?}");
}

#[test]
fn when_animate_writes_an_svg_frame_expect_units_and_large_text() {
    let out = scratch("figures-animate-svg");
    run_ok(&["animate", graph_path("ribbon_a.ron").to_str().unwrap(), "--out", out.to_str().unwrap(), "--format", "svg", "--frames-per-cycle", "4"]);
    assert!(out.join("folds.gif").exists());
    let t = texts(&std::fs::read_to_string(out.join("folds_frame.svg")).unwrap());
    check_text(&t, "folds_frame.svg");
    for label in ["cm²", "ratio", "EGG k₁/(A_c + k₂)", "time (ms)"] {
        assert!(t.iter().any(|x| x.text == label), "folds_frame.svg has no `{label}`");
    }
}

#[test]
fn when_format_or_dpi_is_bad_expect_exit_two_before_any_run() {
    let out = scratch("figures-bad");
    let graph = graph_path("two_mass_a.ron");
    for (args, message) in [(vec!["--format", "bmp"], "--format must be png or svg, got `bmp`"), (vec!["--dpi", "0"], "--dpi must be 10 to 1200, got 0")] {
        let mut all = vec!["plot", graph.to_str().unwrap(), "--out", out.to_str().unwrap()];
        all.extend(args);
        let (code, _, err) = cli(&all);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(message), "{err}");
    }
}

#[test]
fn when_freezing_a_uniform_tube_at_instants_expect_its_continuous_tube_resonances_at_each() {
    // The machinery of the formant tracks (frozen-instant AC at each frame,
    // on the tracks' own 5 Hz grid) on graphs/uniform_tube.ron, a 17.5 cm ×
    // 5 cm² tube with the Flanagan load: the exact continuous tube gives
    // 475.4, 1429.8, 2392.7, 3364.6 Hz (tests/tube.rs); the 35-section
    // ladder's dispersion is 0.37% at F4, so 0.5% as there. No contour moves
    // this tube, so every instant must give the same numbers, and `plot`
    // draws no tracks for it (tract_moves is false).
    let g = phonate_tests::load_graph("uniform_tube.ron", &[]);
    let frames = phonate_cli::commands::plot::frozen_resonances(&g, &[0.0, 0.03, 0.07], 5000.0, 5.0).unwrap();
    for (t, f) in &frames {
        for (k, exact) in [475.4, 1429.8, 2392.7, 3364.6].iter().enumerate() {
            assert!(phonate_tests::rel(f[k], *exact) < 0.005, "t = {t} s: F{} = {} Hz, exact {exact}", k + 1, f[k]);
        }
        assert_eq!(f, &frames[0].1, "a tract without contours is the same at every instant");
    }
    assert!(phonate_cli::commands::plot::formant_tracks(&g, 0.01).unwrap().is_empty());
}

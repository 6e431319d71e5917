//! Cross-checks against ngspice on the netlist that `phonate netlist` exports:
//! the same circuit, solved by an independent simulator. CI installs ngspice
//! (`.ci/run`); these tests fail, not skip, when it is missing.

use std::process::Command;

use phonate_tests::*;

/// The element lines of `phonate netlist GRAPH` (everything before `.options`).
fn element_lines(graph: &str) -> (String, Vec<(String, String)>) {
    let (code, out, err) = cli(&["netlist", graph_path(graph).to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let body: String = out.lines().take_while(|l| !l.starts_with(".options")).map(|l| format!("{l}\n")).collect();
    let measures = out
        .lines()
        .find(|l| l.starts_with("* measures:"))
        .unwrap()
        .trim_start_matches("* measures:")
        .split_whitespace()
        .map(|kv| {
            let (k, v) = kv.split_once('=').unwrap();
            (k.to_string(), v.to_string())
        })
        .collect();
    (body, measures)
}

/// Runs a deck whose `.control` block writes `expect`; ngspice's batch exit code
/// is not meaningful with control blocks, so success is the written file.
fn ngspice(dir: &std::path::Path, deck: &str, expect: &str) {
    std::fs::write(dir.join("deck.cir"), deck).unwrap();
    let _ = std::fs::remove_file(dir.join(expect));
    let out = Command::new("ngspice").arg("-b").arg("deck.cir").current_dir(dir).output().expect("ngspice must be installed (apt-get install ngspice; .ci/run does it)");
    assert!(dir.join(expect).exists(), "ngspice wrote no {expect}: {}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
}

/// Rows of a `wrdata` file (header line first).
fn read_rows(path: &std::path::Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path).unwrap().lines().skip(1).map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect()).collect()
}

fn check_ac(graph: &str) {
    let (body, measures) = element_lines(graph);
    let flow = &measures.iter().find(|m| m.0 == "lips.flow").unwrap().1;
    let dir = scratch(&format!("ngspice_ac_{graph}"));
    let deck = format!("{body}.control\nset wr_singlescale\nset wr_vecnames\noption numdgt=17\nac lin 5000 1 5000\nwrdata ac.txt {flow}\n.endc\n.end\n");
    ngspice(&dir, &deck, "ac.txt");
    let rows = read_rows(&dir.join("ac.txt"));
    let f: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let db: Vec<f64> = rows.iter().map(|r| 10.0 * (r[1] * r[1] + r[2] * r[2]).log10()).collect();
    let spice = phonate_analysis::resonances(&f, &db, 1.0);
    let ours = ac_resonances(&load_graph(graph, &[]), "glottis", "lips.flow", 5000.0, 1.0);
    assert!(spice.len() >= 4 && ours.len() >= 4, "{spice:?} {ours:?}");
    for i in 0..4 {
        let e = rel(ours[i].f_hz, spice[i].f_hz);
        println!("{graph}: F{} phonate {:.3} Hz, ngspice {:.3} Hz, difference {:.2e}", i + 1, ours[i].f_hz, spice[i].f_hz, e);
        // Same circuit, same frequency grid and peak picker: only solver rounding
        // differs, so 0.1% (the bound) is loose; we see ~1e-9.
        assert!(e < 1e-3);
        assert!(rel(ours[i].bandwidth_hz, spice[i].bandwidth_hz) < 1e-3);
    }
}

#[test]
fn when_uniform_tube_netlist_in_ngspice_expect_same_ac_resonances() {
    check_ac("uniform_tube.ron");
}

#[test]
fn when_vowel_a_netlist_in_ngspice_expect_same_ac_resonances() {
    check_ac("vowel_a_tract.ron");
}

#[test]
fn when_vowel_a_fixed_step_transient_in_ngspice_expect_same_samples() {
    // ngspice has no fixed-step mode: it starts with steps of dt/100 that double
    // up to dt (trtol = 1e9 keeps it at tmax = dt afterwards), so its grid ends up
    // shifted by δ from k·dt. The input is therefore zero until t0 = 1 ms (long
    // after that start-up) and phonate is driven by the same smooth function
    // sampled at k·dt − δ; by time invariance both compute the trapezoidal
    // solution on the same grid. ngspice gets the input as a behavioural source
    // (no breakpoints, which would cut its step).
    let (body, measures) = element_lines("vowel_a_tract.ron");
    let flow = &measures.iter().find(|m| m.0 == "lips.flow").unwrap().1;
    let fs = 44100.0;
    let dt = 1.0 / fs;
    let (t0, ramp) = (1e-3, 5e-3);
    let parts = [(150.0, 200.0), (450.0, 80.0), (1050.0, 40.0), (2100.0, 20.0)];
    let g = |t: f64| -> f64 {
        let w = if t < t0 { 0.0 } else if t < t0 + ramp { 0.5 * (1.0 - (std::f64::consts::PI * (t - t0) / ramp).cos()) } else { 1.0 };
        w * parts.iter().map(|(f, a)| a * (2.0 * std::f64::consts::PI * f * t).sin()).sum::<f64>()
    };
    let sum: Vec<String> = parts.iter().map(|(f, a)| format!("{a:.17e}*sin({:.17e}*time)", 2.0 * std::f64::consts::PI * f)).collect();
    let pi = std::f64::consts::PI;
    let src = format!(
        "Bsrc 0 glottis_out I = (time < {t0:e} ? 0 : (time < {:e} ? 0.5*(1-cos({:.17e}*(time-{t0:e}))) : 1)) * ({})",
        t0 + ramp,
        pi / ramp,
        sum.join(" + ")
    );
    let body: String = body.lines().filter(|l| !l.starts_with("Iglottis")).map(|l| format!("{l}\n")).collect();
    let duration = 0.1;
    let dir = scratch("ngspice_tran");
    let deck = format!(
        "{body}{src}\n.options method=trap maxord=2 trtol=1e9 noinit\n.control\nset wr_singlescale\nset wr_vecnames\noption numdgt=17\ntran {dt:.17e} {duration:e} 0 {dt:.17e} uic\nwrdata tran.txt {flow}\n.endc\n.end\n"
    );
    ngspice(&dir, &deck, "tran.txt");
    let rows = read_rows(&dir.join("tran.txt"));
    // The steady grid: every step after start-up is dt; δ = ceil(t/dt)·dt − t.
    // (The last point is ngspice's short step onto tstop, left out.)
    let late: Vec<&Vec<f64>> = rows[..rows.len() - 1].iter().filter(|r| r[0] > 0.5 * t0).collect();
    for w in late.windows(2) {
        assert!(((w[1][0] - w[0][0]) / dt - 1.0).abs() < 1e-9, "ngspice changed its step at t = {}", w[0][0]);
    }
    let delta = (late[0][0] / dt).ceil() * dt - late[0][0];
    // phonate: the same input sampled at k·dt − δ, as a Samples source.
    let steps = (duration * fs).round() as usize;
    let mut csv = String::from("t_s,flow_cm3_s\n");
    for k in 0..=steps + 1 {
        csv.push_str(&format!("{:.17e},{:.17e}\n", k as f64 * dt, g(k as f64 * dt - delta)));
    }
    let csv_path = dir.join("input.csv");
    std::fs::write(&csv_path, csv).unwrap();
    let set = format!("Samples(file: \"{}\")", csv_path.display());
    let graph = load_graph("vowel_a_tract.ron", &[("glottis.waveform", &set), ("glottis.onset_s", "0.0")]);
    let probes = run_probes(&graph);
    let lip = &probes[1];
    let (mut num, mut den, mut n) = (0.0, 0.0, 0);
    for r in &late {
        let k = ((r[0] + delta) / dt).round() as usize;
        if k < lip.len() {
            num += (lip[k] - r[1]).powi(2);
            den += r[1] * r[1];
            n += 1;
        }
    }
    let nrms = (num / den).sqrt();
    println!("transient: δ = {:.4} dt, {n} samples, normalized RMS difference {nrms:.3e}", delta / dt);
    assert!(n > 4000);
    // Same discretization; only rounding differs (ngspice's own start-up steps
    // see an input below 1e-30 of its amplitude). Bound from the issue.
    assert!(nrms < 1e-4, "{nrms}");
}

/// phonate's lip flow (`lips.flow`) sample by sample, t = k·dt from k = 0.
fn phonate_lip_flow(graph: &str) -> Vec<f64> {
    let g = load_graph(graph, &[]);
    let c = phonate_core::circuit::Circuit::build(&g).unwrap();
    let lips = c.element_index("lips").unwrap();
    let flow = c.element(lips).outputs().iter().position(|o| o.name == "flow").unwrap();
    let probe = c.probes.iter().position(|p| p.element == lips && p.output == flow).unwrap_or_else(|| panic!("{graph} has no probe on lips.flow"));
    run_probes(&g).swap_remove(probe)
}

/// ngspice's value at time `t`, linear between its (denser) time points.
fn at(rows: &[Vec<f64>], col: usize, t: f64) -> Option<f64> {
    let j = rows.partition_point(|r| r[0] < t);
    if j == 0 || j >= rows.len() {
        return None;
    }
    let (a, b) = (&rows[j - 1], &rows[j]);
    Some(a[col] + (t - a[0]) / (b[0] - a[0]) * (b[col] - a[col]))
}

/// Runs the netlist `phonate netlist GRAPH` prints, unchanged, and compares
/// its whole `.tran` lip flow with phonate's run of the graph: the RMS of
/// every 10 ms window, and (for a band-limited source) sample by sample.
fn check_whole_run(graph: &str, text: &str) {
    let measures: Vec<&str> = text.lines().find(|l| l.starts_with("* measures:")).unwrap().trim_start_matches("* measures:").split_whitespace().collect();
    // `wrdata tran.txt` writes one time column, then the measures in this order.
    let col = 1 + measures.iter().position(|m| m.starts_with("lips.flow=")).unwrap();
    let dir = scratch(&format!("ngspice_whole_{graph}"));
    ngspice(&dir, text, "tran.txt");
    let rows = read_rows(&dir.join("tran.txt"));
    let ours = phonate_lip_flow(graph);
    let g = load_graph(graph, &[]);
    let dt = 1.0 / g.solver.sample_rate_hz;
    let impulse = std::fs::read_to_string(graph_path(graph)).unwrap().contains("Impulse(");
    // An impulse reaches ngspice half a step later than phonate (sources.rs,
    // FlowSource::netlist: the same volume as a triangle on [0, dt]).
    let shift = if impulse { 0.5 * dt } else { 0.0 };
    let theirs: Vec<Option<f64>> = (0..ours.len()).map(|k| at(&rows, col, k as f64 * dt + shift)).collect();
    let last_t = rows.last().unwrap()[0];
    assert!(last_t >= g.solver.duration_s * (1.0 - 1e-9), "{graph}: ngspice stopped at {last_t} s");
    let window = (0.01 / dt).round() as usize;
    let (mut num, mut den) = (0.0, 0.0);
    for (w, chunk) in ours.chunks(window).enumerate().filter(|(_, c)| c.len() == window) {
        let pairs: Vec<(f64, f64)> = chunk.iter().enumerate().filter_map(|(i, &a)| theirs[w * window + i].map(|b| (a, b))).collect();
        let rms = |f: &dyn Fn(&(f64, f64)) -> f64| (pairs.iter().map(|p| f(p).powi(2)).sum::<f64>() / pairs.len() as f64).sqrt();
        let (ra, rb) = (rms(&|p| p.0), rms(&|p| p.1));
        num += pairs.iter().map(|p| (p.0 - p.1).powi(2)).sum::<f64>();
        den += pairs.iter().map(|p| p.1 * p.1).sum::<f64>();
        // ngspice steps the same circuit at ≤ dt (a few trapezoid sub-steps
        // and a backward-Euler step after each breakpoint of the PWL), phonate
        // at dt: their difference is phonate's step error, measured at 3.1%
        // sample by sample for vowel_a_tract against phonate at 4× the rate,
        // 1.2% here, and below 0.5% in each window's RMS (3.6% in the first
        // window of the impulse, the half-step start). 5% bounds that and
        // catches a source that stops early (the window's RMS drops to ~0).
        assert!(rel(ra, rb) < 0.05, "{graph}: window {w} ({:.2} s): lip-flow RMS phonate {ra:.4}, ngspice {rb:.4}", w as f64 * 0.01);
    }
    let nrms = (num / den).sqrt();
    println!("{graph}: {} ngspice points over {last_t:.3} s, normalized RMS difference of the lip flow {nrms:.3e}", rows.len());
    if !impulse {
        // Sample by sample (band-limited pulses): the 1.2% step error above, 3% bound.
        assert!(nrms < 0.03, "{graph}: {nrms}");
    }
}

#[test]
fn when_every_linear_graph_netlist_in_ngspice_expect_phonate_lip_flow_over_the_whole_run() {
    let mut dir: Vec<_> = std::fs::read_dir(repo_root().join("graphs")).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == "ron")).collect();
    dir.sort();
    let mut linear = Vec::new();
    for path in &dir {
        let name = path.file_name().unwrap().to_str().unwrap().to_string();
        let (code, out, err) = cli(&["netlist", path.to_str().unwrap()]);
        match code {
            0 => linear.push((name, out)),
            // Refused: only because a node has no SPICE form (the glottis),
            // or a field follows a contour (a netlist holds one value).
            _ => assert!(code == 2 && (err.contains("has no linear SPICE form") || err.contains("follows a contour; the netlist holds its value at t = 0")), "{name}: exit {code}: {err}"),
        }
    }
    let names: Vec<&str> = linear.iter().map(|l| l.0.as_str()).collect();
    // The graphs without a glottis; a new one joins this check by itself.
    assert_eq!(names, ["nasal_a.ron", "uniform_tube.ron", "vowel_a_flanagan.ron", "vowel_a_stevens.ron", "vowel_a_tract.ron"]);
    std::thread::scope(|s| {
        for (name, text) in &linear {
            s.spawn(move || check_whole_run(name, text));
        }
    });
}

#[test]
fn when_two_mass_netlist_without_allow_partial_expect_refused_with_the_glottis_named() {
    let path = graph_path("two_mass_a.ron");
    let (code, out, err) = cli(&["netlist", path.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(out.is_empty(), "a refused netlist prints nothing: {out}");
    assert!(err.contains("two_mass_a.ron") && err.contains("node `glottis` has no linear SPICE form"), "{err}");
    let (code, out, err) = cli(&["netlist", path.to_str().unwrap(), "--allow-partial"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning:") && err.contains("node `glottis`"), "{err}");
    assert!(out.contains(".tran") || out.contains("tran "), "{out}");
}

/// A linear graph whose tract follows a contour has no faithful netlist
/// either (a netlist holds one value per element): refused, the contour named.
#[test]
fn when_a_linear_graph_has_a_contour_expect_netlist_refused_naming_it() {
    let path = graph_path("diphthong_ai.ron");
    let (code, out, err) = cli(&["netlist", path.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(out.is_empty(), "a refused netlist prints nothing: {out}");
    assert!(err.contains("`tract.areas_file` follows a contour"), "{err}");
    let (code, _, err) = cli(&["netlist", path.to_str().unwrap(), "--allow-partial"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning:") && err.contains("tract.areas_file"), "{err}");
}

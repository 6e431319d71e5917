//! Issue 19: nothing outside --out, nothing read without bounds, no infinity
//! at exit 0. Each test failed on the code before the fix it guards.

use std::path::{Path, PathBuf};

use phonate_tests::*;

/// A short, valid graph (a flow pulse into a 3-section tube) whose speech probe
/// is named `PROBE`; tests replace it.
const GRAPH: &str = r#"#![enable(implicit_some)]
(
    solver: (sample_rate_hz: 8000.0, duration_s: 0.01),
    nodes: [
        (name: "glottis", kind: {"flow_source": (waveform: Impulse(volume_cm3: 1.0))}),
        (name: "tract", kind: {"area_function": (areas_cm2: [1.0, 2.0, 3.0], section_length_cm: 1.0)}),
        (name: "lips", kind: {"flanagan_radiation": ()}),
    ],
    connections: [["glottis.out", "tract.in"], ["tract.out", "lips.in"]],
    probes: [(name: "PROBE", node: "lips", output: "radiated_pressure")],
)"#;

fn write_graph(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("g.ron");
    std::fs::write(&p, text).unwrap();
    p
}

/// Every file under `dir`, relative to it, sorted.
fn tree(dir: &Path) -> Vec<String> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                out.push(p.strip_prefix(base).unwrap().display().to_string());
            }
        }
    }
    let mut v = Vec::new();
    walk(dir, dir, &mut v);
    v.sort();
    v
}

#[test]
fn when_probe_name_is_a_path_or_breaks_csv_expect_check_and_run_refuse_with_location() {
    let dir = scratch("reliability_names");
    let abs = dir.join("abs_escape");
    let abs_name = abs.display().to_string();
    for name in ["../escaped", abs_name.as_str(), "sp/eech", "lip,flow\\nx"] {
        let g = write_graph(&dir, &GRAPH.replace("PROBE", name));
        let (code, _, err) = cli(&["check", g.to_str().unwrap()]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains("g.ron:10:") && err.contains("field `name`") && err.contains("letters, digits, `_` and `-`"), "{name}: {err}");
        let out = dir.join("sub").join("out");
        let (code, _, err) = cli(&["run", g.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(code, 2, "{name}: {err}");
    }
    // Nothing was written anywhere: not beside --out, not at the absolute path.
    assert_eq!(tree(&dir), vec!["g.ron".to_string()]);
    assert!(!abs.with_extension("wav").exists() && !Path::new(&format!("{abs_name}.wav")).exists());
}

#[test]
fn when_node_name_is_not_an_identifier_expect_exit_two_naming_it() {
    let dir = scratch("reliability_node_names");
    let g = write_graph(&dir, &GRAPH.replace("PROBE", "speech").replace(r#"(name: "lips""#, r#"(name: "li/ps""#).replace("\"lips.in\"", "\"li/ps.in\"").replace("node: \"lips\"", "node: \"li/ps\""));
    let (code, _, err) = cli(&["check", g.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("node `li/ps`") && err.contains("node name `li/ps` has characters other than"), "{err}");
}

/// Runs `check` on a graph whose tract reads `areas_file`, in a thread, so a
/// read that blocks fails the test instead of hanging it.
fn check_with_areas_file(dir: &Path, areas_file: &str) -> (i32, String) {
    let text = GRAPH.replace("PROBE", "speech").replace("areas_cm2: [1.0, 2.0, 3.0], section_length_cm: 1.0", &format!("areas_file: \"{areas_file}\""));
    let g = write_graph(dir, &text);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let (code, _, err) = cli(&["check", g.to_str().unwrap()]);
        let _ = tx.send((code, err));
    });
    rx.recv_timeout(std::time::Duration::from_secs(20)).expect("check blocked on the file")
}

#[test]
fn when_graph_names_dev_zero_or_a_fifo_expect_exit_two_before_reading() {
    let dir = scratch("reliability_special_files");
    let (code, err) = check_with_areas_file(&dir, "/dev/zero");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("node `tract`") && err.contains("/dev/zero") && err.contains("not a regular file"), "{err}");
    let fifo = dir.join("areas.fifo");
    let ok = std::process::Command::new("mkfifo").arg(&fifo).status().map(|s| s.success()).unwrap_or(false);
    assert!(ok, "mkfifo is needed for this test");
    let (code, err) = check_with_areas_file(&dir, "areas.fifo");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("areas.fifo") && err.contains("not a regular file"), "{err}");
    // The graph itself and fit's measured waveform obey the same rule.
    let (code, _, err) = cli(&["check", fifo.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not a regular file"), "{err}");
    let (code, _, err) = cli(&["fit", "--area", "/dev/zero", "--out", dir.join("fit").to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not a regular file"), "{err}");
}

#[test]
fn when_graph_file_larger_than_the_limit_expect_exit_two_naming_the_limit() {
    let dir = scratch("reliability_big_file");
    let big = dir.join("big.csv");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(phonate_core::graph::MAX_INPUT_BYTES + 1).unwrap();
    let (code, err) = check_with_areas_file(&dir, "big.csv");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("64 MiB"), "{err}");
}

#[test]
fn when_graph_starts_with_a_byte_order_mark_expect_it_loads() {
    let dir = scratch("reliability_bom");
    let g = write_graph(&dir, &format!("\u{feff}{}", GRAPH.replace("PROBE", "speech")));
    let (code, _, err) = cli(&["check", g.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn when_a_probe_becomes_infinite_expect_exit_one_naming_probe_time_and_value() {
    let dir = scratch("reliability_inf");
    let g = graph_path("vowel_a_tract.ron");
    let out = dir.join("out");
    let (code, _, err) = cli(&["run", g.to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.02", "--set", "lips.mic_distance_cm=1e-308"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("probe `speech`") && err.contains("inf") && err.contains("t = "), "{err}");
    assert!(!out.join("signals.csv").exists());
}

/// The rows of signals.csv and the `steps` of summary.json in `out`.
fn rows_and_steps(out: &Path) -> (usize, u64) {
    let csv = std::fs::read_to_string(out.join("signals.csv")).unwrap();
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    (csv.lines().count() - 1, s["steps"].as_u64().unwrap())
}

fn run_into(g: &Path, out: &Path, duration_s: &str) -> (i32, String) {
    let (code, _, err) = cli(&["run", g.to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", duration_s]);
    (code, err)
}

#[test]
fn when_a_probe_is_renamed_expect_the_old_wav_gone_and_only_the_new_run_in_out() {
    let dir = scratch("reliability_stale_wav");
    let out = dir.join("out");
    let g = write_graph(&dir, &GRAPH.replace("PROBE", "speech"));
    assert_eq!(run_into(&g, &out, "0.01").0, 0);
    assert!(out.join("speech.wav").exists());
    let g = write_graph(&dir, &GRAPH.replace("PROBE", "voice"));
    assert_eq!(run_into(&g, &out, "0.01").0, 0);
    assert_eq!(tree(&out), vec!["signals.csv", "summary.json", "voice.wav"]);
    // Nothing but --out and its lock is left beside it.
    let beside: Vec<String> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(beside.iter().all(|n| ["out", ".out.lock", "g.ron"].contains(&n.as_str())), "{beside:?}");
}

#[test]
fn when_writing_fails_midway_expect_exit_one_and_the_previous_outputs_whole() {
    let dir = scratch("reliability_write_failure");
    let out = dir.join("out");
    let g = write_graph(&dir, &GRAPH.replace("PROBE", "speech"));
    assert_eq!(run_into(&g, &out, "0.01").0, 0);
    let before = tree(&out);
    assert_eq!(rows_and_steps(&out), (80, 80));
    // A full disk after 2 kB: signals.csv of the new run is cut mid-row.
    phonate_cli::outdir::fail_writes_after(Some(2000));
    let (code, err) = run_into(&g, &out, "0.02");
    phonate_cli::outdir::fail_writes_after(None);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no space left") && err.contains("still holds the previous outputs"), "{err}");
    assert_eq!(tree(&out), before);
    assert_eq!(rows_and_steps(&out), (80, 80));
    let beside: Vec<String> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(!beside.iter().any(|n| n.contains("partial")), "{beside:?}");
}

#[test]
fn when_runs_write_one_out_at_once_expect_one_whole_run_and_the_others_refused() {
    let dir = scratch("reliability_concurrent");
    let out = dir.join("out");
    let g = write_graph(&dir, &GRAPH.replace("PROBE", "speech"));
    let durations = ["1", "2", "3", "4", "5", "6"];
    let handles: Vec<_> = durations
        .iter()
        .map(|d| {
            let (g, out, d) = (g.clone(), out.clone(), d.to_string());
            std::thread::spawn(move || run_into(&g, &out, &d))
        })
        .collect();
    let results: Vec<(i32, String)> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    for (code, err) in &results {
        assert!(*code == 0 || (*code == 2 && err.contains("being written by another phonate run")), "{code}: {err}");
    }
    assert!(results.iter().any(|r| r.0 == 0));
    let (rows, steps) = rows_and_steps(&out);
    assert_eq!(rows as u64, steps, "signals.csv and summary.json are of one run");
}

#[test]
fn when_out_cannot_be_created_expect_exit_two_before_the_run() {
    let dir = scratch("reliability_out_unwritable");
    std::fs::write(dir.join("file"), "").unwrap();
    let out = dir.join("file").join("out");
    let (code, err) = run_into(&graph_path("two_mass_a.ron"), &out, "60");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cannot create"), "{err}");
}

/// The stop flag of a sweep is the process's (SIGINT's): sweeps of these tests run one at a time.
static SWEEPS: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn sweep(out: &Path, extra: &[&str]) -> (i32, String, String) {
    let g = graph_path("uniform_tube.ron");
    let mut args = vec!["sweep", g.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "1"];
    if !extra.contains(&"--duration-s") {
        args.extend(["--duration-s", "0.002"]);
    }
    args.extend_from_slice(extra);
    cli(&args)
}

fn first_column(out: &Path) -> Vec<String> {
    std::fs::read_to_string(out.join("sweep.csv")).unwrap().lines().skip(1).map(|l| l.split(',').next().unwrap().to_string()).collect()
}

#[test]
fn when_sweeping_decimal_steps_expect_the_values_as_written_and_a_failure_exits_one() {
    let _one = SWEEPS.lock().unwrap_or_else(|p| p.into_inner());
    let dir = scratch("reliability_sweep_values");
    let out = dir.join("out");
    let (code, _, err) = sweep(&out, &["--set", "tract.section_length_cm=0.75:0.95:0.1"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(first_column(&out), ["0.75", "0.85", "0.95"]);
    // Every run failing used to exit 0.
    // Every run failing (here, a probe that overflows) used to exit 0.
    let (code, _, err) = sweep(&out, &["--set", "lips.mic_distance_cm=1e-308:2e-308:1e-308"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("2 of 2 runs failed"), "{err}");
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert!(text.lines().nth(1).unwrap().contains("is inf at t ="), "{text}");
}

#[test]
fn when_a_sweep_is_stopped_expect_finished_rows_kept_and_resume_to_finish_the_rest() {
    let _one = SWEEPS.lock().unwrap_or_else(|p| p.into_inner());
    let dir = scratch("reliability_sweep_resume");
    let out = dir.join("out");
    // Stop after the third finished run, as Ctrl-C does (the handler sets the same flag).
    let (tx, rx) = std::sync::mpsc::channel::<()>();
    let watcher = std::thread::spawn({
        let out = out.clone();
        move || loop {
            let partial = std::fs::read_dir(out.parent().unwrap()).unwrap().flatten().find(|e| e.file_name().to_string_lossy().contains("partial"));
            if let Some(p) = partial {
                let rows = std::fs::read_to_string(p.path().join("sweep.csv")).map(|t| t.lines().count()).unwrap_or(0);
                if rows >= 4 {
                    phonate_cli::commands::sweep_rows::request_stop();
                    return;
                }
            }
            if rx.try_recv().is_ok() {
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    });
    let (code, _, err) = sweep(&out, &["--set", "tract.section_length_cm=0.5:2.0:0.05", "--duration-s", "0.05"]);
    let _ = tx.send(());
    watcher.join().unwrap();
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("interrupted") && err.contains("--resume"), "{err}");
    let kept = first_column(&out);
    assert!(kept.len() >= 3 && kept.len() < 31, "{kept:?}");
    let (code, out_text, err) = sweep(&out, &["--set", "tract.section_length_cm=0.5:2.0:0.05", "--duration-s", "0.05", "--resume"]);
    assert_eq!(code, 0, "{err}");
    assert!(out_text.contains(&format!("{} kept from before", kept.len())), "{out_text}");
    let all = first_column(&out);
    assert_eq!(all.len(), 31);
    assert_eq!(&all[..3], ["0.5", "0.55", "0.6"]);
}

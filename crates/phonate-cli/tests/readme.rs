//! The README's examples run as printed: every command line of a ```sh block
//! in README.md that starts with `phonate` or `cargo run --release --` is
//! given verbatim to `sh -c` (the shell's quoting included) in a scratch
//! directory holding copies of graphs/ and data/, with the built `phonate`
//! binary on PATH (and a `cargo` on PATH that runs `cargo run --release -- ARGS`
//! as that binary), and must exit 0 and write what the README says it writes.
//! Lines that run other things (`cargo test`, the custom-node binary, which
//! examples/custom-node/tests runs) are listed in `NOT_RUN_HERE`; any other
//! line fails the test, so a new example is never skipped silently.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Command lines of the README this test does not run, and where they are run.
const NOT_RUN_HERE: &[(&str, &str)] = &[
    ("cargo test --release --workspace", "CI runs it (.ci/run)"),
    ("pip install ./python", "CI runs it in a fresh virtual environment (.ci/run), and python/tests/test_readme.py runs the README's Python block"),
    ("cargo run --release -p phonate-custom-node --", "examples/custom-node/tests/helmholtz.rs runs the graph through that binary's entry point"),
];

/// The command lines of the ```sh blocks, with `\` continuations joined and comments dropped.
fn sh_commands(readme: &str) -> Vec<String> {
    let (mut out, mut in_sh, mut pending) = (Vec::new(), false, String::new());
    for line in readme.lines() {
        let t = line.trim();
        if t.starts_with("```") {
            in_sh = t == "```sh";
            continue;
        }
        if !in_sh || (pending.is_empty() && (t.is_empty() || t.starts_with('#'))) {
            continue;
        }
        match t.strip_suffix('\\') {
            Some(head) => pending.push_str(&format!("{} ", head.trim_end())),
            None => {
                pending.push_str(t);
                out.push(std::mem::take(&mut pending));
            }
        }
    }
    out
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// The value after `--out` in a command line.
fn out_dir(cmd: &str) -> Option<String> {
    let words: Vec<&str> = cmd.split_whitespace().collect();
    words.windows(2).find(|w| w[0] == "--out").map(|w| w[1].to_string())
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

/// What the README says each command writes (section "What you get", the
/// command table and "Comparing radiation models").
fn check_outputs(dir: &Path, cmd: &str, stdout: &str) {
    let words: Vec<&str> = cmd.split_whitespace().collect();
    let sub = if words[0] == "phonate" { words[1] } else { words[4] };
    let out = out_dir(cmd).map(|o| dir.join(o));
    match sub {
        "run" => {
            let out = out.expect("run takes --out");
            let header = std::fs::read_to_string(out.join("signals.csv")).unwrap();
            assert!(header.starts_with("t_s,"), "{cmd}: signals.csv starts with t_s");
            assert!(out.join("speech.wav").is_file(), "{cmd}: speech.wav");
            let s = json(&out.join("summary.json"));
            for key in ["graph", "sample_rate_hz", "duration_s", "steps", "wall_time_s", "realtime_factor", "probes", "wav"] {
                assert!(s.get(key).is_some(), "{cmd}: summary.json has no `{key}`");
            }
            if cmd.contains("--wav float") {
                assert_eq!(s["wav"]["speech"]["sample_unit"], "Pa", "{cmd}: a float WAV in pascals");
            }
        }
        "compare" => {
            let out = out.expect("compare takes --out");
            assert!(out.join("compare.png").metadata().unwrap().len() > 1000, "{cmd}: compare.png");
            let j = json(&out.join("compare.json"));
            let graphs = j["graphs"].as_array().unwrap();
            // The README's figures for /ɑ/: F3 bandwidth 63.9 Hz (Flanagan),
            // 70.1 Hz (Stevens), 66.7 Hz (exact piston), printed to 0.1 Hz;
            // F1–F3 move by less than 0.1%.
            let printed = [("flanagan", 63.9), ("stevens", 70.1), ("piston", 66.7)];
            for g in graphs {
                let label = g["label"].as_str().unwrap();
                let (_, bw) = printed.iter().find(|(k, _)| label.contains(k)).unwrap_or_else(|| panic!("{cmd}: unexpected graph {label}"));
                let b3 = g["resonances"][2]["bandwidth_hz"].as_f64().unwrap();
                assert!((b3 - bw).abs() < 0.05, "{cmd}: {label}: F3 bandwidth {b3:.2} Hz, README says {bw}");
                for d in g["differences_from_first"].as_array().unwrap().iter().take(3) {
                    assert!(d["f_relative"].as_f64().unwrap().abs() < 1e-3, "{cmd}: {label}: {d}");
                }
            }
        }
        "netlist" => {
            let file = cmd.rsplit_once('>').map(|(_, f)| dir.join(f.trim())).expect("the README redirects the netlist to a file");
            let text = std::fs::read_to_string(file).unwrap();
            assert!(text.contains("\ntran ") && text.contains("\nac lin "), "{cmd}: a netlist with .ac and .tran blocks");
        }
        "nodes" => assert!(stdout.contains("flow_source") && stdout.contains("two_mass_glottis"), "{cmd}: lists the kinds"),
        other => panic!("{cmd}: the test does not know what `{other}` writes; add it to check_outputs"),
    }
}

#[test]
fn when_readme_examples_run_as_printed_expect_exit_zero_and_the_outputs_it_names() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).parent().and_then(Path::parent).unwrap();
    let readme = std::fs::read_to_string(repo.join("README.md")).unwrap();
    let dir: PathBuf = repo.join("target").join("test-scratch").join("readme");
    let _ = std::fs::remove_dir_all(&dir);
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    copy_dir(&repo.join("graphs"), &dir.join("graphs"));
    copy_dir(&repo.join("data"), &dir.join("data"));
    let phonate = env!("CARGO_BIN_EXE_phonate");
    std::os::unix::fs::symlink(phonate, bin.join("phonate")).unwrap();
    let cargo = format!(
        "#!/bin/sh\n# `cargo run --release -- ARGS` of the README, as the built binary.\nif [ \"$1 $2 $3\" = \"run --release --\" ]; then shift 3; exec \"{phonate}\" \"$@\"; fi\necho \"README test: no stand-in for: cargo $*\" >&2\nexit 97\n"
    );
    std::fs::write(bin.join("cargo"), cargo).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(bin.join("cargo"), std::fs::Permissions::from_mode(0o755)).unwrap();
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let mut ran = 0;
    for cmd in sh_commands(&readme) {
        if let Some((_, why)) = NOT_RUN_HERE.iter().find(|(prefix, _)| cmd.starts_with(prefix)) {
            println!("not run here ({why}): {cmd}");
            continue;
        }
        assert!(cmd.starts_with("phonate ") || cmd.starts_with("cargo run --release -- "), "a README shell line this test cannot run: `{cmd}`");
        let start = std::time::Instant::now();
        let out = Command::new("sh").arg("-c").arg(&cmd).current_dir(&dir).env("PATH", &path).output().unwrap();
        let (so, se) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(out.status.success(), "`{cmd}` exited {:?}:\n{so}{se}", out.status.code());
        check_outputs(&dir, &cmd, &so);
        println!("ok ({:.1} s): {cmd}", start.elapsed().as_secs_f64());
        ran += 1;
    }
    // The quick start, the vowel swap, the float WAV, the netlist and the two
    // comparisons: fewer means the extraction lost a block.
    assert!(ran >= 6, "only {ran} README commands found");
}

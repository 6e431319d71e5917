//! `cargo xtask bench-peers`: phonate beside the simulators a user would pick
//! instead, timed in one run on this machine (ratios, not absolute numbers):
//! (a) ngspice on `phonate netlist graphs/vowel_a_tract.ron` with the same fixed
//! step, (b) Praat's articulatory synthesis of a 1 s sustained vowel (Create
//! Speaker, Create Artword, To Sound), (c) VocalTractLab's two-mass synthesis of
//! 1 s of /a/ (PyPI `vocaltractlab-cython`), (d) pyLeTalker 0.1.0's default
//! simulation against `graphs/body_cover_letalker.ron`, the same configuration
//! (1 s each), in the venv of tests/pyletalker/setup.sh (pure Python: with
//! numba installed, pyLeTalker 0.1.0 fails to build its jitclasses, whose specs
//! are dicts and sets instead of (name, type) pairs).
//! (e) 64-run sweeps (two_mass_a over tension × lung pressure, vowel_a_tract
//! over its pulse train's F0), `--jobs 1`, one voice at a time and in SIMD
//! lanes (`--lanes auto`), per voice, and those per-voice figures against
//! the peers' single runs.
//! Praat and VocalTractLab run other models, so the comparison is the job (1 s
//! of a sustained vowel), not the circuit. Missing peers are installed
//! (apt-get, a venv under target/peers).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{bail, Context, Result};

const RUNS: usize = 3;

fn sh(cmd: &mut Command) -> Result<String> {
    let out = cmd.output().with_context(|| format!("cannot start {cmd:?}"))?;
    if !out.status.success() {
        bail!("{cmd:?} failed: {}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr))
}

fn have(tool: &str) -> bool {
    Command::new("sh").arg("-c").arg(format!("command -v {tool}")).output().map(|o| o.status.success()).unwrap_or(false)
}

fn apt_install(pkg: &str) -> Result<()> {
    eprintln!("installing {pkg} with apt-get");
    sh(Command::new("apt-get").arg("update").arg("-qq"))?;
    sh(Command::new("apt-get").args(["install", "-y", "-qq", pkg]).env("DEBIAN_FRONTEND", "noninteractive"))?;
    Ok(())
}

fn min_time(mut f: impl FnMut() -> Result<f64>) -> Result<f64> {
    let mut best = f64::INFINITY;
    for _ in 0..RUNS {
        best = best.min(f()?);
    }
    Ok(best)
}

/// phonate's own wall time per audio second (summary.json, solver loop only).
fn phonate(root: &Path, graph: &str, dir: &Path) -> Result<f64> {
    let bin = root.join("target/release/phonate");
    min_time(|| {
        let out = dir.join(graph.replace(".ron", ""));
        sh(Command::new(&bin).args(["run", &format!("graphs/{graph}"), "--out", out.to_str().unwrap(), "--duration-s", "1"]).current_dir(root))?;
        let s: String = std::fs::read_to_string(out.join("summary.json"))?;
        let wall = s.split("\"wall_time_s\":").nth(1).and_then(|r| r.split([',', '\n']).next()).and_then(|v| v.trim().parse::<f64>().ok()).context("no wall_time_s")?;
        Ok(wall)
    })
}

/// ngspice on the exported netlist, a fixed 1/44100 s step over 1 s. The source
/// becomes a SIN (a PWL would add a breakpoint, and a step cut, per sample).
fn ngspice(root: &Path, dir: &Path) -> Result<f64> {
    if !have("ngspice") {
        apt_install("ngspice")?;
    }
    let text = sh(Command::new(root.join("target/release/phonate")).args(["netlist", "graphs/vowel_a_tract.ron"]).current_dir(root))?;
    let body: String = text.lines().take_while(|l| !l.starts_with(".options")).filter(|l| !l.starts_with("* measures")).map(|l| {
        if l.starts_with("Iglottis") {
            let f: Vec<&str> = l.split_whitespace().collect();
            format!("{} {} {} SIN(0 250 120)\n", f[0], f[1], f[2])
        } else {
            format!("{l}\n")
        }
    }).collect();
    let dt = 1.0 / 44100.0;
    let deck = format!("{body}.options method=trap trtol=1e9 noinit\n.control\ntran {dt:.17e} 1 0 {dt:.17e} uic\nquit\n.endc\n.end\n");
    std::fs::write(dir.join("vowel_a.cir"), deck)?;
    min_time(|| {
        let t = Instant::now();
        let _ = Command::new("ngspice").args(["-b", "vowel_a.cir"]).current_dir(dir).output()?;
        Ok(t.elapsed().as_secs_f64())
    })
}

const PRAAT_SCRIPT: &str = r#"# Praat articulatory synthesis of 1 s of a sustained vowel; prints the synthesis time.
speaker = Create Speaker: "speaker", "Female", "2"
artword = Create Artword: "vowel", 1.0
Set target: 0.0, 0.1, "Lungs"
Set target: 0.02, 0.0, "Lungs"
Set target: 1.0, 0.0, "Lungs"
Set target: 0.0, 0.5, "Interarytenoid"
Set target: 1.0, 0.5, "Interarytenoid"
Set target: 0.0, 0.4, "Hyoglossus"
Set target: 1.0, 0.4, "Hyoglossus"
selectObject: speaker, artword
t0 = stopwatch
To Sound: 22050, 25, 36, 0, 0, 0, 0, 0, 0, 0, 0
t = stopwatch
writeInfoLine: "synth_seconds=", fixed$(t, 4)
"#;

fn praat(dir: &Path) -> Result<f64> {
    if !have("praat") {
        apt_install("praat")?;
    }
    std::fs::write(dir.join("vowel.praat"), PRAAT_SCRIPT)?;
    min_time(|| {
        let out = sh(Command::new("praat").args(["--run", "vowel.praat"]).current_dir(dir))?;
        out.split("synth_seconds=").nth(1).and_then(|v| v.split_whitespace().next()).and_then(|v| v.parse().ok()).context("praat printed no synth_seconds")
    })
}

const VTL_SCRIPT: &str = r#"# VocalTractLab two-mass synthesis of 1 s of /a/ at 120 Hz; prints the best time.
import os, re, sys, tempfile, time
import numpy as np
import vocaltractlab_cython as vtl
import vocaltractlab_cython.VocalTractLabApi as api
text = open(api.DEFAULT_SPEAKER_PATH).read()
text = re.sub(r'(<glottis_model type="([^"]+)" selected=")(\d)(")',
              lambda m: m.group(1) + ('1' if m.group(2) == 'Two-mass model' else '0') + m.group(4), text)
path = os.path.join(tempfile.mkdtemp(), 'twomass.speaker')
open(path, 'w').write(text)
api._close(); api._initialize(path)
k = vtl.get_constants()
frames = int(round(1.0 * k['sr_audio'] / k['n_samples_per_state'])) + 1
tract = vtl.get_shape('a', params='tract')
glottis = vtl.get_shape('modal', params='glottis')
names = [d['name'] for d in vtl.get_param_info('glottis')]
glottis[names.index('F0')] = 120.0
best = min((lambda t0: (vtl.synth_block(np.tile(tract, (frames, 1)), np.tile(glottis, (frames, 1)), state_samples=k['n_samples_per_state']), time.perf_counter() - t0)[1])(time.perf_counter()) for _ in range(int(sys.argv[1])))
print(f"synth_seconds={best:.4f}")
"#;

fn vtl(root: &Path, dir: &Path) -> Result<f64> {
    let venv = root.join("target/peers/venv");
    let py = venv.join("bin/python");
    if !py.exists() {
        eprintln!("installing vocaltractlab-cython into {}", venv.display());
        sh(Command::new("python3").args(["-m", "venv"]).arg(&venv))?;
        sh(Command::new(venv.join("bin/pip")).args(["install", "-q", "vocaltractlab-cython", "numpy"]))?;
    }
    std::fs::write(dir.join("vtl_twomass.py"), VTL_SCRIPT)?;
    let out = sh(Command::new(&py).args(["vtl_twomass.py", &RUNS.to_string()]).current_dir(dir))?;
    out.split("synth_seconds=").nth(1).and_then(|v| v.split_whitespace().next()).and_then(|v| v.parse().ok()).context("VTL printed no synth_seconds")
}

const PYLETALKER_SCRIPT: &str = r#"# pyLeTalker 0.1.0: 1 s of letalker.sim's default run (LeTalkerVocalFolds, 'aa', default lungs, trachea, lips); prints the best time.
import sys, time
import numpy as np
import letalker as lt
from letalker.core import has_numba
def once():
    t0 = time.perf_counter()
    with np.errstate(all="ignore"):
        lt.sim(lt.fs, lt.LeTalkerVocalFolds(), "aa")
    return time.perf_counter() - t0
best = min(once() for _ in range(int(sys.argv[1])))
print(f"synth_seconds={best:.4f} numba={has_numba}")
"#;

/// pyLeTalker's best time for 1 s, in the venv of tests/pyletalker/setup.sh
/// (made when missing).
fn pyletalker(root: &Path, dir: &Path) -> Result<f64> {
    let py = root.join("target/pyletalker-venv/bin/python");
    if !py.exists() {
        sh(Command::new("sh").arg("tests/pyletalker/setup.sh").current_dir(root))?;
    }
    std::fs::write(dir.join("pyletalker_1s.py"), PYLETALKER_SCRIPT)?;
    let out = sh(Command::new(&py).args(["pyletalker_1s.py", &RUNS.to_string()]).current_dir(dir))?;
    out.split("synth_seconds=").nth(1).and_then(|v| v.split_whitespace().next()).and_then(|v| v.parse().ok()).context("pyLeTalker printed no synth_seconds")
}

/// phonate against pyLeTalker on the same configuration (rows appended,
/// ratios printed); pyLeTalker's time.
fn pyletalker_rows(root: &Path, dir: &Path) -> Option<f64> {
    let ours = phonate(root, "body_cover_letalker.ron", dir);
    let theirs = pyletalker(root, dir);
    let rows = [("phonate", "body_cover_letalker.ron, 1 s", &ours), ("pyLeTalker", "its default run (the same configuration), 1 s", &theirs)];
    for (tool, job, t) in rows {
        match t {
            Ok(v) => println!("{tool:<14} {job:<52} {v:>14.4}"),
            Err(e) => println!("{tool:<14} {job:<52} {:>14}   ({e:#})", "failed"),
        }
    }
    if let (Ok(p), Ok(v)) = (&ours, &theirs) {
        println!("pyLeTalker / phonate (1 s of the same body-cover configuration): {:.0}x", v / p);
    }
    theirs.ok()
}

/// Per-voice wall seconds per audio second of a 64-run `phonate sweep`
/// (`--jobs 1`, 0.25 s each): the summed `wall_time_s` column (the solver
/// loops; a batch's runs share its time) over 16 s of audio.
fn sweep_per_voice(root: &Path, dir: &Path, graph: &str, sets: &[&str], lanes: &str) -> Result<f64> {
    let bin = root.join("target/release/phonate");
    min_time(|| {
        let out = dir.join(format!("sweep_{}_{lanes}", graph.replace(".ron", "")));
        let mut cmd = Command::new(&bin);
        cmd.args(["sweep", &format!("graphs/{graph}"), "--out", out.to_str().unwrap(), "--duration-s", "0.25", "--jobs", "1", "--lanes", lanes]);
        for s in sets {
            cmd.args(["--set", s]);
        }
        sh(cmd.current_dir(root))?;
        let text = std::fs::read_to_string(out.join("sweep.csv"))?;
        let mut lines = text.lines();
        let col = lines.next().context("empty sweep.csv")?.split(',').position(|h| h == "wall_time_s").context("no wall_time_s column")?;
        let (mut total, mut runs) = (0.0, 0);
        for l in lines {
            total += l.split(',').nth(col).and_then(|v| v.parse::<f64>().ok()).context("a run without wall_time_s")?;
            runs += 1;
        }
        if runs != 64 {
            bail!("{graph}: {runs} rows, expected 64");
        }
        Ok(total / (64.0 * 0.25))
    })
}

/// The sweep rows: 64 variants, one at a time and in lanes (`--lanes auto`).
fn sweep_rows(root: &Path, dir: &Path) -> Vec<(String, Result<f64>, Result<f64>)> {
    let cases: [(&str, &[&str]); 2] = [
        ("two_mass_a.ron", &["glottis.tension_q=0.8:1.5:0.1", "lungs.pressure_cmh2o=5:12:1"]),
        ("vowel_a_tract.ron", &["glottis.f0_scale=0.8:1.43:0.01"]),
    ];
    println!("{:<52} {:>14} {:>14} {:>7}", "sweep of 64 runs, 0.25 s each, --jobs 1", "lanes 1", "lanes auto", "ratio");
    let mut out = Vec::new();
    for (graph, sets) in cases {
        let one = sweep_per_voice(root, dir, graph, sets, "1");
        let auto = sweep_per_voice(root, dir, graph, sets, "auto");
        let cell = |r: &Result<f64>| r.as_ref().map_or_else(|e| format!("failed ({e:#})"), |v| format!("{v:.4}"));
        let ratio = match (&one, &auto) {
            (Ok(a), Ok(b)) => format!("{:.2}", b / a),
            _ => "-".into(),
        };
        println!("{:<52} {:>14} {:>14} {:>7}", format!("{graph} (per-voice s per audio s)"), cell(&one), cell(&auto), ratio);
        out.push((graph.to_string(), one, auto));
    }
    out
}

pub fn run(root: &Path) -> Result<()> {
    sh(Command::new("cargo").args(["build", "--release", "-p", "phonate-cli"]).current_dir(root))?;
    let dir: PathBuf = root.join("target/peers");
    std::fs::create_dir_all(&dir)?;
    let mut rows: Vec<(String, String, Result<f64>)> = Vec::new();
    let ph_tract = phonate(root, "vowel_a_tract.ron", &dir);
    let glottis_graph = ["two_mass_a.ron", "ribbon_a.ron"].into_iter().find(|g| root.join("graphs").join(g).exists());
    let ph_voice = glottis_graph.map(|g| (g, phonate(root, g, &dir)));
    rows.push(("phonate".into(), "vowel_a_tract.ron (44 sections, pulse train)".into(), ph_tract));
    if let Some((g, t)) = ph_voice {
        rows.push(("phonate".into(), format!("{g} (self-contained voice)"), t));
    }
    rows.push(("ngspice".into(), "netlist of vowel_a_tract.ron, fixed 1/44100 s".into(), ngspice(root, &dir)));
    rows.push(("Praat".into(), "articulatory synthesis, Female, 2 masses, 1 s".into(), praat(&dir)));
    rows.push(("VocalTractLab".into(), "two-mass synthesis of /a/, 1 s".into(), vtl(root, &dir)));
    println!("{:<14} {:<52} {:>14}", "tool", "job (1 s of audio)", "s per audio s");
    for (tool, job, t) in &rows {
        match t {
            Ok(v) => println!("{tool:<14} {job:<52} {v:>14.4}"),
            Err(e) => println!("{tool:<14} {job:<52} {:>14}   ({e:#})", "failed"),
        }
    }
    let get = |i: usize| rows.get(i).and_then(|r| r.2.as_ref().ok().copied());
    let voice_idx = if rows.len() == 5 { Some(1) } else { None };
    let peer = |name: &str| rows.iter().find(|r| r.0 == name).and_then(|r| r.2.as_ref().ok().copied());
    println!();
    if let (Some(p), Some(n)) = (get(0), peer("ngspice")) {
        println!("ngspice / phonate on the same tract netlist and step: {:.0}x", n / p);
    }
    let voice = voice_idx.and_then(get).or(get(0));
    for peer_name in ["Praat", "VocalTractLab"] {
        if let (Some(p), Some(v)) = (voice, peer(peer_name)) {
            println!("{peer_name} / phonate (1 s of a sustained vowel): {:.0}x", v / p);
        }
    }
    if let Some(p) = voice {
        println!("phonate real-time factor (voice job): {:.1}x faster than real time", 1.0 / p);
    }
    println!();
    let theirs = pyletalker_rows(root, &dir);
    println!();
    let sweeps = sweep_rows(root, &dir);
    // Per voice in a sweep with lanes, against the peers' single runs.
    let lane_voice = sweeps.iter().find(|s| s.0 == "two_mass_a.ron").and_then(|s| s.2.as_ref().ok().copied());
    let lane_tract = sweeps.iter().find(|s| s.0 == "vowel_a_tract.ron").and_then(|s| s.2.as_ref().ok().copied());
    if let (Some(p), Some(n)) = (lane_tract, peer("ngspice")) {
        println!("ngspice / phonate per voice in a lane sweep of vowel_a_tract: {:.0}x", n / p);
    }
    for (peer_name, t) in [("Praat", peer("Praat")), ("VocalTractLab", peer("VocalTractLab")), ("pyLeTalker", theirs)] {
        if let (Some(p), Some(v)) = (lane_voice, t) {
            println!("{peer_name} / phonate per voice in a lane sweep of two_mass_a: {:.0}x", v / p);
        }
    }
    Ok(())
}

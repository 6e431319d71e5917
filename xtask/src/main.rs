//! `cargo xtask <task>`: repository chores of phonate (the alias is in
//! `.cargo/config.toml`). Run `cargo xtask help` for the list.

mod bench_peers;

use std::process::Command;

use anyhow::{bail, Context, Result};

const HELP: &str = "\
cargo xtask <task>

  ci       tidy, then .ci/run (installs ngspice if missing, then cargo test --release --workspace)
  tidy     repository rules: no ignored tests, every graph named by a test, //! header lines, docs/nodes.md fresh,
           crates/*/src files <= 700 lines and functions <= 120 lines (or a `// One piece:` comment saying why)
  docs     regenerate docs/nodes.md from the node registry (= phonate nodes --markdown)
  golden   refresh tests/golden/*.json (probe RMS, AC resonances, voice measures of every graph in graphs/)
  figures  regenerate docs/figures/*_ac.png (AC response of every graph in graphs/)
  bench-peers  phonate beside ngspice, Praat and VocalTractLab, timed in one run (installs missing peers)
";

fn tidy() -> Result<()> {
    let root = xtask::repo_root();
    let mut problems = xtask::tidy::check(&root);
    problems.extend(xtask::tidy::size_limits(&root).iter().map(|v| v.to_string()));
    if problems.is_empty() {
        println!("tidy: ok");
        return Ok(());
    }
    for p in &problems {
        eprintln!("tidy: {p}");
    }
    bail!("tidy: {} problem(s)", problems.len())
}

fn main() -> Result<()> {
    let task = std::env::args().nth(1).unwrap_or_else(|| "help".into());
    let root = xtask::repo_root();
    match task.as_str() {
        "ci" => {
            tidy()?;
            let status = Command::new("bash").arg(root.join(".ci").join("run")).current_dir(&root).status().context("running .ci/run")?;
            if !status.success() {
                bail!(".ci/run failed ({status})");
            }
        }
        "tidy" => tidy()?,
        "docs" => {
            let p = xtask::nodes_md_path();
            std::fs::create_dir_all(p.parent().unwrap())?;
            std::fs::write(&p, xtask::nodes_markdown()).with_context(|| format!("writing {}", p.display()))?;
            println!("wrote {}", p.display());
        }
        "golden" => {
            for p in xtask::golden::refresh()? {
                println!("wrote {}", p.display());
            }
        }
        "figures" => {
            for p in xtask::figures::refresh()? {
                println!("wrote {}", p.display());
            }
        }
        "bench-peers" => bench_peers::run(&root)?,
        "help" | "-h" | "--help" => print!("{HELP}"),
        other => bail!("unknown task `{other}`\n\n{HELP}"),
    }
    Ok(())
}

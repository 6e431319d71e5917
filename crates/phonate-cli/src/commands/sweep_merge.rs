//! `phonate sweep-merge DIR… --out DIR`: joins the sweep.csv files of a
//! sharded sweep (`phonate sweep … --shard I/N`, one directory per shard)
//! into the sweep.csv that one unsharded sweep writes: the same header, the
//! same rows in the same (grid) order, byte for byte. Each shard's
//! directory says which block of the grid it holds in `shard.json`, so the
//! directories may be given in any order; every shard must be there once
//! and complete.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use serde_json::json;

use super::sweep::Shard;
use crate::outdir::OutDir;
use crate::CliError;

/// The file a shard's sweep writes beside its sweep.csv.
pub const SHARD_FILE: &str = "shard.json";

#[derive(Args, Debug)]
pub struct SweepMergeArgs {
    /// The output directories of the shards (any order).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output directory (sweep.csv).
    #[arg(long)]
    pub out: PathBuf,
}

/// Which block of which grid a shard's sweep.csv holds.
#[derive(Clone, Debug, PartialEq)]
pub struct ShardInfo {
    pub shard: Shard,
    pub grid_rows: usize,
    pub first_row: usize,
    pub rows: usize,
    pub swept: Vec<String>,
}

impl ShardInfo {
    pub fn to_json(&self) -> String {
        let v = json!({"shard": self.shard.index, "shards": self.shard.count, "grid_rows": self.grid_rows, "first_row": self.first_row, "rows": self.rows, "swept": self.swept});
        serde_json::to_string_pretty(&v).expect("a JSON value serializes")
    }

    fn from_json(text: &str) -> Result<ShardInfo, String> {
        let v: serde_json::Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
        let n = |k: &str| v[k].as_u64().map(|x| x as usize).ok_or_else(|| format!("`{k}` is missing or not a whole number"));
        let swept = v["swept"].as_array().and_then(|a| a.iter().map(|s| s.as_str().map(str::to_string)).collect::<Option<Vec<_>>>()).ok_or("`swept` is missing or not a list of strings")?;
        let shard = Shard::new(n("shard")?, n("shards")?).map_err(|e| e.to_string())?;
        Ok(ShardInfo { shard, grid_rows: n("grid_rows")?, first_row: n("first_row")?, rows: n("rows")?, swept })
    }
}

/// One shard's directory as read: its facts, header line and row lines.
struct ShardCsv {
    dir: PathBuf,
    info: ShardInfo,
    header: String,
    rows: Vec<String>,
}

fn read_shard(dir: &Path) -> Result<ShardCsv, CliError> {
    let bad = |file: &str, m: String| CliError::BadInput(format!("{}: {m}", dir.join(file).display()));
    let text = phonate_core::graph::read_input_text(&dir.join(SHARD_FILE)).map_err(|m| bad(SHARD_FILE, format!("{m} (is this the --out of a `phonate sweep --shard I/N`?)")))?;
    let info = ShardInfo::from_json(&text).map_err(|m| bad(SHARD_FILE, m))?;
    let csv = phonate_core::graph::read_input_text(&dir.join("sweep.csv")).map_err(|m| bad("sweep.csv", m))?;
    let mut lines = csv.lines();
    let header = lines.next().ok_or_else(|| bad("sweep.csv", "empty file".into()))?.to_string();
    let rows: Vec<String> = lines.map(str::to_string).collect();
    if rows.len() != info.rows {
        return Err(bad("sweep.csv", format!("shard {}/{} is incomplete: {} of its {} rows; finish it with `phonate sweep … --shard {}/{} --resume`", info.shard.index, info.shard.count, rows.len(), info.rows, info.shard.index, info.shard.count)));
    }
    Ok(ShardCsv { dir: dir.to_path_buf(), info, header, rows })
}

/// The joined sweep.csv text of `shards` (checked to be every shard of one grid once).
fn merge(mut shards: Vec<ShardCsv>) -> Result<String, CliError> {
    let first = &shards[0].info;
    let (count, grid_rows, swept) = (first.shard.count, first.grid_rows, first.swept.clone());
    for s in &shards {
        if s.info.shard.count != count || s.info.grid_rows != grid_rows || s.info.swept != swept {
            return Err(CliError::BadInput(format!(
                "{} is shard {}/{} of a {}-row grid over {}, but {} is of {count} shards of a {grid_rows}-row grid over {}: not the same sweep",
                s.dir.display(), s.info.shard.index, s.info.shard.count, s.info.grid_rows, s.info.swept.join(","), shards[0].dir.display(), swept.join(",")
            )));
        }
    }
    shards.sort_by_key(|s| s.info.shard.index);
    for w in shards.windows(2) {
        if w[0].info.shard.index == w[1].info.shard.index {
            return Err(CliError::BadInput(format!("{} and {} are both shard {}/{count}", w[0].dir.display(), w[1].dir.display(), w[0].info.shard.index)));
        }
    }
    let missing: Vec<String> = (0..count).filter(|i| !shards.iter().any(|s| s.info.shard.index == *i)).map(|i| format!("{i}/{count}")).collect();
    if !missing.is_empty() {
        return Err(CliError::BadInput(format!("shard {} missing: give the --out directory of every shard 0/{count} … {}/{count}", missing.join(", "), count - 1)));
    }
    let n_axes = swept.len();
    // A shard whose runs all failed has no metric columns (its header is the
    // swept fields and `error`); every other shard has the full header.
    let full: Vec<&ShardCsv> = shards.iter().filter(|s| s.header.split(',').count() > n_axes + 1).collect();
    let header = full.first().map_or_else(|| shards[0].header.clone(), |s| s.header.clone());
    if let Some(other) = full.iter().find(|s| s.header != header) {
        return Err(CliError::BadInput(format!("{}: sweep.csv's columns differ from {}'s", other.dir.display(), full[0].dir.display())));
    }
    let n_metrics = header.split(',').count() - n_axes - 1;
    let mut text = header.clone();
    text.push('\n');
    for s in &shards {
        for row in &s.rows {
            if s.header == header {
                text.push_str(row);
            } else {
                // values…,error → values…,(empty metric)…,error, as one sweep writes a failed row.
                let fields: Vec<&str> = row.splitn(n_axes + 1, ',').collect();
                text.push_str(&fields[..n_axes].join(","));
                text.push_str(&",".repeat(n_metrics + 1));
                text.push_str(fields.get(n_axes).copied().unwrap_or(""));
            }
            text.push('\n');
        }
    }
    Ok(text)
}

pub fn run(a: &SweepMergeArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let shards = a.dirs.iter().map(|d| read_shard(d)).collect::<Result<Vec<_>, _>>()?;
    let (count, grid_rows) = (shards[0].info.shard.count, shards[0].info.grid_rows);
    let text = merge(shards)?;
    let od = OutDir::begin(&a.out)?;
    od.write("sweep.csv", text.as_bytes())?;
    od.commit()?;
    let _ = writeln!(out, "{count} shards, {grid_rows} rows -> {}", a.out.join("sweep.csv").display());
    Ok(())
}

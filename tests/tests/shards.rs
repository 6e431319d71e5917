//! `phonate sweep --shard I/N` and `phonate sweep-merge`: the shards of a
//! sweep, run apart and merged, are byte for byte the sweep.csv of one
//! unsharded sweep (the reference is that unsharded run of the same grid),
//! but for the two columns that time the runs (`wall_time_s`,
//! `realtime_factor`), which differ between any two runs, even two unsharded
//! ones; they are blanked in both before the comparison.

use std::path::{Path, PathBuf};

use phonate_tests::*;

/// Runs `phonate sweep` of two_mass_a over `sets` into `out` (0.05 s runs:
/// past the lungs' 0.02 s onset, so the voice metrics are numbers, and short
/// enough for a test of 50 runs).
fn sweep(out: &Path, sets: &[&str], extra: &[&str]) -> (i32, String) {
    let g = graph_path("two_mass_a.ron");
    let mut args = vec!["sweep", g.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "2", "--duration-s", "0.05"];
    for s in sets {
        args.extend(["--set", s]);
    }
    args.extend(extra);
    let (code, _, err) = cli(&args);
    (code, err)
}

/// Runs the `n` shards of the sweep into `dir/shard_i`, then merges them (in
/// reverse order, which the merge must not care about) into `dir/merged`.
fn sharded(dir: &Path, sets: &[&str], n: usize, expect_code: i32) -> String {
    let mut outs: Vec<PathBuf> = Vec::new();
    for i in 0..n {
        let out = dir.join(format!("shard_{i}"));
        let (code, err) = sweep(&out, sets, &["--shard", &format!("{i}/{n}")]);
        assert!(code == 0 || code == expect_code, "shard {i}/{n}: exit {code}: {err}");
        assert!(out.join("shard.json").exists());
        outs.push(out);
    }
    outs.reverse();
    let merged = dir.join("merged");
    let mut args = vec!["sweep-merge".to_string()];
    args.extend(outs.iter().map(|o| o.to_str().unwrap().to_string()));
    args.extend(["--out".to_string(), merged.to_str().unwrap().to_string()]);
    let (code, _, err) = cli(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 0, "merge of {n} shards: {err}");
    std::fs::read_to_string(merged.join("sweep.csv")).unwrap()
}

/// `text` with the fields of the timing columns emptied. The error field
/// (last, perhaps quoted with commas) stays whole: only the header's count
/// of fields is split.
fn untimed(text: &str) -> String {
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let timing: Vec<usize> = header.iter().enumerate().filter(|(_, h)| ["wall_time_s", "realtime_factor"].contains(h)).map(|(i, _)| i).collect();
    text.lines()
        .enumerate()
        .map(|(n, l)| {
            let mut f: Vec<&str> = l.splitn(header.len(), ',').collect();
            for i in &timing {
                if n > 0 && *i < f.len() {
                    f[*i] = "";
                }
            }
            f.join(",") + "\n"
        })
        .collect()
}

#[test]
fn when_a_sweep_is_sharded_1_2_3_7_ways_and_merged_expect_the_unsharded_sweep_csv_byte_for_byte() {
    let dir = scratch("shards_two_axes");
    // 5 × 2 = 10 rows: 3 and 7 do not divide it, so shards differ in size.
    let sets = ["glottis.tension_q=0.8:1.6:0.2", "lungs.pressure_cmh2o=6:8:2"];
    let (code, err) = sweep(&dir.join("whole"), &sets, &[]);
    assert_eq!(code, 0, "{err}");
    let whole = std::fs::read_to_string(dir.join("whole").join("sweep.csv")).unwrap();
    assert_eq!(whole.lines().count(), 11, "header and 10 rows:\n{whole}");
    for n in [1, 2, 3, 7] {
        let merged = sharded(&dir.join(format!("n{n}")), &sets, n, 0);
        assert!(untimed(&merged) == untimed(&whole), "{n} shards merged differ from the unsharded sweep:\n{merged}\nvs\n{whole}");
    }
}

#[test]
fn when_a_shard_holds_only_failed_runs_or_none_expect_the_merge_still_equal_to_one_sweep() {
    // mic_distance_cm = 0 does not load (it must be > 0): that row is an error
    // row. With 3 shards of 3 rows the last shard holds only it, so its
    // sweep.csv has no metric columns; with 7 shards four are empty.
    let dir = scratch("shards_failed");
    let sets = ["lips.mic_distance_cm=20:0:-10"];
    let (code, err) = sweep(&dir.join("whole"), &sets, &[]);
    assert_eq!(code, 1, "a failed row exits 1: {err}");
    let whole = std::fs::read_to_string(dir.join("whole").join("sweep.csv")).unwrap();
    assert!(whole.lines().nth(3).unwrap().starts_with("0,,"), "{whole}");
    for n in [3, 7] {
        let merged = sharded(&dir.join(format!("n{n}")), &sets, n, 1);
        assert!(untimed(&merged) == untimed(&whole), "{n} shards merged differ from the unsharded sweep:\n{merged}\nvs\n{whole}");
    }
}

#[test]
fn when_shard_is_malformed_or_a_shard_is_missing_expect_exit_two() {
    let dir = scratch("shards_bad");
    let sets = ["glottis.tension_q=0.8:1.0:0.2"];
    for bad in ["2/2", "1/0", "one/2", "1"] {
        let (code, err) = sweep(&dir.join("bad"), &sets, &["--shard", bad]);
        assert_eq!(code, 2, "--shard {bad}: {err}");
        assert!(err.contains("--shard") && err.contains("0 <= I < N"), "{err}");
    }
    let (code, err) = sweep(&dir.join("s0"), &sets, &["--shard", "0/2"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = cli(&["sweep-merge", dir.join("s0").to_str().unwrap(), "--out", dir.join("m").to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("shard 1/2 missing"), "{err}");
    let (code, _, err) = cli(&["sweep-merge", dir.join("s0").to_str().unwrap(), dir.join("s0").to_str().unwrap(), "--out", dir.join("m").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("are both shard 0/2"), "{err}");
}

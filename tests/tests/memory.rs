//! A run's memory does not grow with its duration (issue 19): probes stream to
//! disk. One test in its own binary, so the process's peak RSS is this run's.

use phonate_tests::*;

/// The process's peak resident set (VmHWM), MB.
fn peak_rss_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let kb: f64 = status.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)).and_then(|v| v.parse().ok()).unwrap();
    kb / 1024.0
}

#[test]
fn when_running_minutes_of_vowel_a_tract_expect_peak_memory_under_200_mb() {
    // Ten minutes (the case: 26 M steps, a 1.8 GB CSV, ~40 s) with
    // PHONATE_LONG_TESTS=1; one minute otherwise. Before streaming, every
    // probe was held and cloned: 60 s of two_mass_a peaked at 410 MB.
    let duration = if std::env::var_os("PHONATE_LONG_TESTS").is_some() { "600" } else { "60" };
    let out = scratch("memory_long_run").join("out");
    let (code, _, err) = cli(&["run", graph_path("vowel_a_tract.ron").to_str().unwrap(), "--duration-s", duration, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let peak = peak_rss_mb();
    // 200 MB is the bound; streamed, the run needs ~25 MB whatever its length.
    assert!(peak < 200.0, "peak RSS {peak:.0} MB");
    let rows = std::io::BufRead::lines(std::io::BufReader::new(std::fs::File::open(out.join("signals.csv")).unwrap())).count();
    assert_eq!(rows as f64 - 1.0, duration.parse::<f64>().unwrap() * 44100.0);
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}

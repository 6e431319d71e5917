"""Python against the CLI, measured in one run on one machine (ratios, not
absolute numbers; python/tests has no timed test).

1. One second of two_mass_a.ron: the whole `Graph.run` call from Python
   (load, build, stepping, the numpy arrays) against the simulation time
   the CLI reports for the same run (summary.json's `wall_time_s`: its
   stepping, with signals.csv and the WAV streamed). Target: at most 5%
   more. Reading `r.summary` (the voice measures, which the CLI does after
   its `wall_time_s` ends) is timed apart.
2. A sweep of 64 runs: `phonate.sweep` against the `phonate sweep` process
   with the same --jobs, both wall-clock. Target: within 5%.

Repetitions alternate CLI and Python so that load on a shared machine falls
on both; the medians are compared.

    python python/benchmarks/bench.py [--reps 5] [--jobs 2]
"""

import argparse
import json
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import phonate

REPO = Path(__file__).resolve().parents[2]
GRAPH = REPO / "graphs" / "two_mass_a.ron"
BIN = Path(os.environ.get("PHONATE_BIN", REPO / "target" / "release" / "phonate"))


def cli(*args):
    subprocess.run([str(BIN), *map(str, args)], check=True, capture_output=True)


def one_second(reps):
    cli_s, py_s, py_sim_s, summary_s = [], [], [], []
    g = phonate.Graph.load(str(GRAPH))
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(reps):
            out = Path(tmp) / f"run{i}"
            cli("run", GRAPH, "--out", out, "--duration-s", "1.0")
            cli_s.append(json.loads((out / "summary.json").read_text())["wall_time_s"])
            t = time.perf_counter()
            r = g.run(duration_s=1.0)
            py_s.append(time.perf_counter() - t)
            t = time.perf_counter()
            py_sim_s.append(r.summary["wall_time_s"])
            summary_s.append(time.perf_counter() - t)
    return statistics.median(cli_s), statistics.median(py_s), statistics.median(py_sim_s), statistics.median(summary_s)


def sweep_64(reps, jobs):
    q = [round(0.8 + 0.01 * i, 2) for i in range(64)]
    cli_s, py_s = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(reps):
            t = time.perf_counter()
            subprocess.run([str(BIN), "sweep", str(GRAPH), "--set", "glottis.tension_q=0.8:1.43:0.01", "--duration-s", "0.1", "--jobs", str(jobs), "--out", f"{tmp}/s{i}"], capture_output=True)
            cli_s.append(time.perf_counter() - t)
            t = time.perf_counter()
            rows = phonate.sweep(str(GRAPH), grid={"glottis.tension_q": np.array(q)}, jobs=jobs, duration_s=0.1)
            py_s.append(time.perf_counter() - t)
            assert len(rows) == 64
    return statistics.median(cli_s), statistics.median(py_s)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    cli_s, py_s, py_sim_s, summary_s = one_second(a.reps)
    print(f"1 s of two_mass_a: CLI simulation {cli_s:.3f} s; Python Graph.run {py_s:.3f} s (its stepping {py_sim_s:.3f} s): {100 * (py_s / cli_s - 1):+.1f}% (target <= +5%); then r.summary {summary_s:.3f} s")
    cli_s, py_s = sweep_64(a.reps, a.jobs)
    print(f"64-run sweep, --jobs {a.jobs}: CLI {cli_s:.3f} s; Python {py_s:.3f} s: {100 * (py_s / cli_s - 1):+.1f}% (target within 5%)")


if __name__ == "__main__":
    main()

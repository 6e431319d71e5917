"""Graph.run against `phonate run` on every graph of graphs/: the same
samples, bit for bit (signals.csv holds each value as its shortest
round-trip decimal, so float() of a cell is the CLI's f64 exactly), and the
same summary.json values but for the two that time the run."""

import numpy as np
import pytest

import phonate
from conftest import GRAPHS, all_graphs, cli_ok, read_csv
import json

# Long enough for every graph's onset (the latest is 0.02 s) and a few
# glottal cycles; short enough for ten graphs twice each.
DURATION_S = 0.06
# Differ between any two runs of the same graph, CLI or not.
TIMING_KEYS = {"wall_time_s", "realtime_factor"}


def untimed_summary(s):
    return {k: v for k, v in s.items() if k not in TIMING_KEYS and k != "wav"}


def cli_run(tmp_path, graph, *extra):
    out = tmp_path / "out"
    cli_ok("run", GRAPHS / graph, "--out", out, *extra)
    header, rows = read_csv(out / "signals.csv")
    columns = {h: np.array([float(r[i]) for r in rows]) for i, h in enumerate(header)}
    with open(out / "summary.json") as f:
        summary = json.load(f)
    return columns, summary


def assert_same_run(r, columns, summary):
    assert np.array_equal(r.t_s, columns["t_s"])
    assert list(r.signals) == [h for h in columns if h != "t_s"], "keys are signals.csv's columns, in order"
    for name, x in r.signals.items():
        assert x.dtype == np.float64
        # Bit-identical: the same f64 (array_equal is exact; NaN never occurs, runs stop on one).
        assert np.array_equal(x, columns[name]), name
    assert untimed_summary(r.summary) == untimed_summary(summary)
    assert set(summary) - set(r.summary) == {"wav"}


@pytest.mark.parametrize("graph", all_graphs())
def test_run_gives_the_cli_samples_and_summary(tmp_path, graph):
    columns, summary = cli_run(tmp_path, graph, "--duration-s", DURATION_S)
    r = phonate.Graph.load(str(GRAPHS / graph)).run(duration_s=DURATION_S)
    assert_same_run(r, columns, summary)


def test_set_and_sample_rate_equal_the_cli_options(tmp_path):
    columns, summary = cli_run(tmp_path, "two_mass_a.ron", "--duration-s", "0.05", "--sample-rate-hz", "22050", "--set", "glottis.tension_q=1.2")
    r = phonate.Graph.load(str(GRAPHS / "two_mass_a.ron"), set={"glottis.tension_q": 1.2}).run(duration_s=0.05, sample_rate_hz=22050.0)
    assert_same_run(r, columns, summary)
    assert r.summary["sample_rate_hz"] == 22050


def test_a_run_longer_than_the_voice_window_measures_the_voice_as_the_cli(tmp_path):
    # 3 s at 44.1 kHz is 132300 steps, past the 2^17 = 131072-step window the
    # streamed CLI run keeps for the voice measures: the library must measure
    # on the same window (steady_from_s counts from the run's start).
    columns, summary = cli_run(tmp_path, "two_mass_a.ron", "--duration-s", "3.0")
    r = phonate.Graph.load(str(GRAPHS / "two_mass_a.ron")).run(duration_s=3.0)
    assert r.summary["steps"] == 132300
    assert_same_run(r, columns, summary)


def test_from_str_resolves_relative_paths_against_base_dir():
    text = (GRAPHS / "two_mass_a.ron").read_text()
    a = phonate.Graph.from_str(text, base_dir=str(GRAPHS)).run(duration_s=0.03)
    b = phonate.Graph.load(str(GRAPHS / "two_mass_a.ron")).run(duration_s=0.03)
    for k in b.signals:
        assert np.array_equal(a.signals[k], b.signals[k]), k
    assert a.summary["graph"] == "<string>"

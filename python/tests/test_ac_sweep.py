"""Graph.ac against `phonate ac` (resonances.json, response.csv) and
phonate.sweep against `phonate sweep` (sweep.csv), shards included."""

import json

import numpy as np
import pytest

import phonate
from conftest import GRAPHS, cli_ok, read_csv

TIMING_KEYS = {"wall_time_s", "realtime_factor"}


@pytest.mark.parametrize("graph,at", [("vowel_a_tract.ron", None), ("uniform_tube.ron", None), ("f0_glide.ron", 0.6)])
def test_ac_equals_the_cli_resonances_and_response(tmp_path, graph, at):
    out = tmp_path / "out"
    extra = ["--at", str(at)] if at is not None else []
    cli_ok("ac", GRAPHS / graph, "--out", out, "--f-max-hz", "5000", "--df-hz", "2", *extra)
    a = phonate.Graph.load(str(GRAPHS / graph)).ac(f_max_hz=5000.0, df_hz=2.0, at=at or 0.0)
    with open(out / "resonances.json") as f:
        expected = json.load(f)["resonances"]
    # JSON floats read back exactly: the same resonances, bit for bit.
    assert a["resonances"] == expected
    assert len(expected) >= 3
    header, rows = read_csv(out / "response.csv")
    assert header == ["f_hz", "magnitude_db", "phase_rad"]
    assert np.array_equal(a["f_hz"], [float(r[0]) for r in rows])
    # response.csv rounds to 9 decimals ({:.9}): agreement to half a unit of the last one.
    assert np.max(np.abs(a["magnitude_db"] - np.array([float(r[1]) for r in rows]))) <= 5e-10
    assert np.max(np.abs(a["phase_rad"] - np.array([float(r[2]) for r in rows]))) <= 5e-10
    # magnitude is |H|; magnitude_db is 10·log10 |H|² (to rounding of the log).
    assert np.allclose(20 * np.log10(a["magnitude"]), a["magnitude_db"], rtol=0, atol=1e-9)


def cell(text):
    return None if text == "" else float(text)


def assert_rows_equal_csv(rows, path):
    header, csv_rows = read_csv(path)
    assert len(rows) == len(csv_rows)
    for row, line in zip(rows, csv_rows):
        assert list(row) == header, "a row's keys are sweep.csv's header, in order"
        for k, text in zip(header, line):
            if k in TIMING_KEYS:
                continue
            if k == "error":
                assert row[k] == (text or None)
            else:
                assert row[k] == cell(text), k


def test_sweep_equals_the_cli_sweep_csv(tmp_path):
    out = tmp_path / "out"
    cli_ok("sweep", GRAPHS / "two_mass_a.ron", "--out", out, "--set", "glottis.tension_q=0.8:1.2:0.2", "--set", "lungs.pressure_cmh2o=8", "--duration-s", "0.12", "--jobs", "2")
    # The CLI's grid values are the decimals 0.8, 1.0, 1.2 (rounded to 15 digits, sweep.rs).
    rows = phonate.sweep(str(GRAPHS / "two_mass_a.ron"), grid={"glottis.tension_q": np.array([0.8, 1.0, 1.2])}, set={"lungs.pressure_cmh2o": 8}, jobs=2, duration_s=0.12)
    assert_rows_equal_csv(rows, out / "sweep.csv")
    assert all(r["error"] is None and r["voice.f0_hz"] > 0 for r in rows)


def test_sweep_shards_are_disjoint_blocks_that_join_into_the_whole_grid():
    kw = dict(grid={"glottis.tension_q": [0.8, 1.0, 1.2, 1.4], "lungs.pressure_cmh2o": [6.0, 8.0]}, jobs=2, duration_s=0.03)
    whole = phonate.sweep(str(GRAPHS / "two_mass_a.ron"), **kw)
    assert [(r["glottis.tension_q"], r["lungs.pressure_cmh2o"]) for r in whole][:3] == [(0.8, 6.0), (0.8, 8.0), (1.0, 6.0)]
    strip = lambda rows: [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in rows]
    for n in (1, 3, 7):
        parts = [phonate.sweep(str(GRAPHS / "two_mass_a.ron"), shard=(i, n), **kw) for i in range(n)]
        assert strip([r for p in parts for r in p]) == strip(whole), n
    with pytest.raises(phonate.GraphError):
        phonate.sweep(str(GRAPHS / "two_mass_a.ron"), shard=(3, 3), **kw)


def test_sweep_rows_do_not_depend_on_the_lanes():
    # Runs stepped together in SIMD lanes give the rows of runs alone (the
    # Rust tests hold their samples to the bit, tests/tests/lanes.rs).
    kw = dict(grid={"glottis.tension_q": [0.8, 0.9, 1.0, 1.1, 1.2], "lungs.pressure_cmh2o": [6.0, 8.0]}, jobs=1, duration_s=0.05)
    strip = lambda rows: [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in rows]
    one = phonate.sweep(str(GRAPHS / "two_mass_a.ron"), lanes=1, **kw)
    assert all(r["error"] is None for r in one)
    for lanes in ("auto", 4, "8"):
        assert strip(phonate.sweep(str(GRAPHS / "two_mass_a.ron"), lanes=lanes, **kw)) == strip(one), lanes
    for bad in (3, "two"):
        with pytest.raises(phonate.GraphError, match="lanes"):
            phonate.sweep(str(GRAPHS / "two_mass_a.ron"), lanes=bad, **kw)


def test_sweep_failed_rows_carry_the_error_like_the_csv(tmp_path):
    out = tmp_path / "out"
    code = __import__("conftest").cli("sweep", GRAPHS / "two_mass_a.ron", "--out", out, "--set", "lips.mic_distance_cm=20:0:-10", "--duration-s", "0.03", "--jobs", "1")[0]
    assert code == 1
    rows = phonate.sweep(str(GRAPHS / "two_mass_a.ron"), grid={"lips.mic_distance_cm": [20.0, 10.0, 0.0]}, jobs=1, duration_s=0.03)
    assert_rows_equal_csv(rows, out / "sweep.csv")
    assert "must be > 0" in rows[2]["error"] and rows[2]["voice.f0_hz"] is None


def test_nodes_is_the_cli_nodes_json_list():
    assert phonate.nodes() == json.loads(cli_ok("nodes", "--json"))["nodes"]

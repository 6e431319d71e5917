"""Controls given as numpy arrays are the same contour as one written in
the graph's `controls:` (linear by default), and as `--control FILE.csv`."""

import numpy as np
import pytest

import phonate
from conftest import GRAPHS, cli_ok, read_csv

CONTOUR = [(0.0, 6.0), (0.03, 10.0)]


def test_numpy_controls_equal_the_contour_written_in_the_graph(tmp_path):
    text = (GRAPHS / "two_mass_a.ron").read_text().rstrip()
    assert text.endswith(")")
    points = ", ".join(f"({t!r}, {v!r})" for t, v in CONTOUR)
    written = text[:-1] + f'    controls: [(path: "lungs.pressure_cmh2o", points: [{points}], interpolation: Linear)],\n)'
    in_graph = phonate.Graph.from_str(written, base_dir=str(GRAPHS)).run(duration_s=0.05)
    t = np.array([p[0] for p in CONTOUR])
    v = np.array([p[1] for p in CONTOUR])
    from_numpy = phonate.Graph.load(str(GRAPHS / "two_mass_a.ron")).run(duration_s=0.05, controls={"lungs.pressure_cmh2o": (t, v)})
    without = phonate.Graph.load(str(GRAPHS / "two_mass_a.ron")).run(duration_s=0.05)
    for k in in_graph.signals:
        assert np.array_equal(from_numpy.signals[k], in_graph.signals[k]), k
    # The contour changed the run (the file's pressure is a constant 8 cm H2O).
    assert not np.array_equal(from_numpy.signals["glottal_flow_cm3_s"], without.signals["glottal_flow_cm3_s"])
    # And --control with the same points in a CSV file gives the same samples.
    csv = tmp_path / "p.csv"
    csv.write_text("t_s,value\n" + "".join(f"{t!r},{v!r}\n" for t, v in CONTOUR))
    out = tmp_path / "out"
    cli_ok("run", GRAPHS / "two_mass_a.ron", "--out", out, "--duration-s", "0.05", "--control", f"lungs.pressure_cmh2o={csv}")
    header, rows = read_csv(out / "signals.csv")
    i = header.index("glottal_flow_cm3_s")
    assert np.array_equal(np.array([float(r[i]) for r in rows]), from_numpy.signals["glottal_flow_cm3_s"])


def test_a_control_point_out_of_range_is_a_graph_error_naming_the_control_node_field_and_point():
    t, v = np.array([0.0, 0.1]), np.array([0.05, 2.0])
    g = phonate.Graph.load(str(GRAPHS / "two_mass_a.ron"))
    with pytest.raises(phonate.GraphError) as e:
        g.run(duration_s=0.01, controls={"glottis.rest_area_cm2": (t, v)})
    # The range is rest_area_cm2's declared one (two_mass.rs: between(-1.0, 1.0)).
    assert str(e.value) == 'controls["glottis.rest_area_cm2"]: node `glottis`: field `rest_area_cm2`: point 2: must be between -1 and 1, got 2'

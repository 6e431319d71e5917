"""Bad input raises phonate.GraphError with the message the CLI prints
(`error: …` on stderr, exit 2), for each GraphError case of
tests/tests/errors.rs; failures while running raise SimulationError with
the CLI's exit-1 message. The reference is the CLI run on the same input."""

import pytest

import phonate
from conftest import GRAPHS, cli_error

# tests/tests/errors.rs's valid graph; each case corrupts one piece of it.
GOOD = """#![enable(implicit_some)]
(
    nodes: [
        (name: "glottis", kind: {"flow_source": (waveform: Impulse(volume_cm3: 1.0))}),
        (name: "tract", kind: {"area_function": (areas_cm2: [1.0, 2.0, 3.0], section_length_cm: 1.0)}),
        (name: "lips", kind: {"flanagan_radiation": ()}),
    ],
    connections: [["glottis.out", "tract.in"], ["tract.out", "lips.in"]],
    probes: [(name: "u", node: "lips", output: "flow")],
)"""

FLOATING = """(
    nodes: [
        (name: "glottis", kind: {"flow_source": (waveform: Impulse(volume_cm3: 1.0))}),
        (name: "end", kind: {"closed_end": ()}),
    ],
    connections: [["glottis.out", "end.in"]],
)"""

# (case, graph text) pairs, as errors.rs builds them.
TEXT_CASES = [
    ("kind", GOOD.replace('{"flanagan_radiation": ()}', '{"flanagan_radation": ()}')),
    ("unknown_field", GOOD.replace("section_length_cm: 1.0", "section_length: 1.0")),
    ("missing", GOOD.replace("(volume_cm3: 1.0)", "()")),
    (
        "range",
        GOOD.replace("areas_cm2: [1.0, 2.0, 3.0], section_length_cm: 1.0", "areas_cm2: [1.0, 0.0, 3.0], section_length_cm: -1.0").replace(
            '{"flanagan_radiation": ()}', '{"flanagan_radiation": (mic_distance_cm: inf)}'
        ),
    ),
    (
        "negative_r",
        GOOD.replace(
            '(name: "lips", kind: {"flanagan_radiation": ()}),',
            '(name: "lips", kind: {"flanagan_radiation": ()}),\n        (name: "leak", kind: {"resistance": (resistance_dyn_s_cm5: -5.0)}),',
        ).replace('["tract.out", "lips.in"]', '["tract.out", "lips.in", "leak.a"], ["leak.b", "ground"]'),
    ),
    ("dangling", GOOD.replace(', ["tract.out", "lips.in"]', "")),
    ("double", GOOD.replace('["tract.out", "lips.in"]', '["tract.out", "lips.in"], ["lips.in", "ground"]')),
    ("floating", FLOATING),
    ("probe", GOOD.replace('(name: "u", node: "lips", output: "flow")', '(name: "u", node: "lip", output: "flow"), (name: "v", node: "lips", output: "velocity")')),
    ("syntax", GOOD.replace("section_length_cm: 1.0)}),", "section_length_cm: 1.0}),")),
    ("no_steps", GOOD.replace("(\n    nodes:", "(\n    solver: (sample_rate_hz: 44100.0, duration_s: 1e-9),\n    nodes:")),
    ("too_many_steps", GOOD.replace("(\n    nodes:", "(\n    solver: (sample_rate_hz: 1e308, duration_s: 0.03),\n    nodes:")),
    ("empty_graph", "(\n    nodes: [],\n    connections: [],\n)"),
]


@pytest.mark.parametrize("case,text", TEXT_CASES, ids=[c for c, _ in TEXT_CASES])
def test_a_bad_graph_file_raises_graph_error_with_the_cli_message(tmp_path, case, text):
    path = tmp_path / "g.ron"
    path.write_text(text)
    code, message = cli_error("check", path)
    assert code == 2
    with pytest.raises(phonate.GraphError) as e:
        phonate.Graph.load(str(path))
    assert str(e.value) == message
    assert isinstance(e.value, phonate.PhonateError)


SET_CASES = [
    ("vowel_a_tract.ron", "tract.area_file", '"x.csv"'),
    ("vowel_a_tract.ron", "trakt.areas_file", '"x.csv"'),
    ("two_mass_a.ron", "glottis.mass1_g", "(1)"),
    ("two_mass_a.ron", "glottis.q", "1"),
]


@pytest.mark.parametrize("graph,path,value", SET_CASES)
def test_a_bad_set_raises_graph_error_with_the_cli_message(graph, path, value):
    g = str(GRAPHS / graph)
    code, message = cli_error("check", g, "--set", f"{path}={value}")
    assert code == 2
    with pytest.raises(phonate.GraphError) as e:
        phonate.Graph.load(g, set={path: value})
    assert str(e.value) == message


@pytest.mark.parametrize("name,csv,column", [("ragged.csv", "length_cm,area_cm2\n8.0,1.0\n9.0,7.0,3.0\n", ""), ("twice.csv", "section,aa(ɑ),aa(a)\n1,1.0,2.0\n2,3.0,4.0\n", "#aa"), ("empty.csv", "", "")])
def test_a_bad_area_table_raises_graph_error_with_the_cli_message(tmp_path, name, csv, column):
    p = tmp_path / name
    p.write_text(csv)
    value = f'"{p}{column}"'
    g = str(GRAPHS / "vowel_a_tract.ron")
    code, message = cli_error("check", g, "--set", f"tract.areas_file={value}")
    assert code == 2
    with pytest.raises(phonate.GraphError) as e:
        phonate.Graph.load(g, set={"tract.areas_file": value})
    assert str(e.value) == message


def test_a_bad_sample_rate_at_run_raises_graph_error_with_the_cli_message(tmp_path):
    g = str(GRAPHS / "vowel_a_tract.ron")
    code, message = cli_error("run", g, "--out", tmp_path / "out", "--sample-rate-hz=-5")
    assert code == 2
    with pytest.raises(phonate.GraphError) as e:
        phonate.Graph.load(g).run(sample_rate_hz=-5.0)
    assert str(e.value) == message


def test_an_ac_grid_too_fine_raises_graph_error_with_the_cli_message(tmp_path):
    g = str(GRAPHS / "vowel_a_tract.ron")
    code, message = cli_error("ac", g, "--out", tmp_path / "out", "--f-max-hz", "1e12", "--df-hz", "1e-3")
    assert code == 2
    with pytest.raises(phonate.GraphError) as e:
        phonate.Graph.load(g).ac(f_max_hz=1e12, df_hz=1e-3)
    assert str(e.value) == message


def test_an_ac_response_overflow_raises_simulation_error_with_the_cli_message(tmp_path):
    g = str(GRAPHS / "uniform_tube.ron")
    code, message = cli_error("ac", g, "--out", tmp_path / "out", "--set", "tract.areas_cm2=[5.0, 1e308]")
    assert code == 1
    with pytest.raises(phonate.SimulationError) as e:
        phonate.Graph.load(g, set={"tract.areas_cm2": [5.0, 1e308]}).ac()
    assert str(e.value) == message
    assert isinstance(e.value, phonate.PhonateError)


def test_a_diverging_run_raises_simulation_error_with_the_cli_message(tmp_path):
    # A microphone at 1e-308 cm takes the radiated pressure past the f64 range
    # (tests/tests/reliability.rs's failing sweep row): exit 1, time, probe, value.
    g = str(GRAPHS / "two_mass_a.ron")
    code, message = cli_error("run", g, "--out", tmp_path / "out", "--duration-s", "0.05", "--set", "lips.mic_distance_cm=1e-308")
    assert code == 1
    with pytest.raises(phonate.SimulationError) as e:
        phonate.Graph.load(g, set={"lips.mic_distance_cm": 1e-308}).run(duration_s=0.05)
    # The CLI adds what became of --out (Python writes no files); the rest is the same words.
    assert message == f"{e.value}; nothing was written to --out {tmp_path / 'out'}: it was not created"
    assert " at t = " in str(e.value)

"""The README's Python block runs as printed, from the repository root (its
paths are relative to it), and gives what its comments name."""

import os
import re

from conftest import REPO


def test_readme_python_block_runs_as_printed():
    text = (REPO / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "README has no ```python block"
    here = os.getcwd()
    os.chdir(REPO)
    try:
        for code in blocks:
            scope = {}
            exec(compile(code, "README.md", "exec"), scope)
    finally:
        os.chdir(here)
    # The first block's names, as its comments describe them.
    r, a, rows = scope["r"], scope["a"], scope["rows"]
    assert len(r.t_s) == len(r.signals["glottal_flow_cm3_s"]) > 0
    assert r.summary["voice"]["f0_hz"] > 0
    assert a["resonances"] and all(x["f_hz"] > 0 for x in a["resonances"])
    # Nine tensions, one row each.
    assert len(rows) == 9

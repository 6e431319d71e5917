"""Shared helpers: the repository, the CLI binary the Python results are
checked against (target/release/phonate, built by `cargo build --release`
or `cargo test --release`; PHONATE_BIN overrides), and runs of it."""

import csv
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
GRAPHS = REPO / "graphs"
PHONATE_BIN = Path(os.environ.get("PHONATE_BIN", REPO / "target" / "release" / "phonate"))


def cli(*args):
    """Runs the phonate CLI; returns (exit code, stdout, stderr)."""
    assert PHONATE_BIN.exists(), f"{PHONATE_BIN} is missing: run `cargo build --release -p phonate-cli` (or set PHONATE_BIN)"
    p = subprocess.run([str(PHONATE_BIN), *map(str, args)], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def cli_ok(*args):
    code, out, err = cli(*args)
    assert code == 0, f"phonate {' '.join(map(str, args))}: exit {code}: {err}"
    return out


def cli_error(*args):
    """The message of a failing CLI call (stderr from `error: ` on, without
    it; `warning: ` lines before it are the graph's warnings) and its exit code."""
    code, _, err = cli(*args)
    assert code != 0, f"phonate {' '.join(map(str, args))} succeeded"
    lines = err.split("\n")
    first = next(i for i, l in enumerate(lines) if l.startswith("error: "))
    assert all(l.startswith("warning: ") for l in lines[:first]), err
    return code, "\n".join(lines[first:])[len("error: "):].rstrip("\n")


def read_csv(path):
    """(header, rows as lists of str) of a CSV file."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def all_graphs():
    return sorted(p.name for p in GRAPHS.glob("*.ron"))


@pytest.fixture
def graphs_dir():
    return GRAPHS

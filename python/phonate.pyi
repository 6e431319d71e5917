"""phonate: physics-based simulation of voice production.

The same library as the `phonate` command line: a run gives the samples and
summary that `phonate run` writes, `Graph.ac` the resonances of
`phonate ac`, `sweep` the rows of `phonate sweep`'s sweep.csv.
"""

from os import PathLike
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, "PathLike[str]"]
_Floats = Union[npt.ArrayLike, Sequence[float]]
_SetValue = Union[str, bool, int, float, Sequence[float]]

class PhonateError(Exception):
    """Base class of every error phonate raises."""

class GraphError(PhonateError):
    """Bad input (the CLI's exit 2), with the CLI's located message."""

class SimulationError(PhonateError):
    """A failure while running (the CLI's exit 1): time, node and value."""

class RunResult:
    """The samples and summary of one run (Graph.run)."""

    @property
    def t_s(self) -> npt.NDArray[np.float64]:
        """Times of the samples, s: step k is at k / sample_rate_hz (signals.csv's t_s)."""
    @property
    def signals(self) -> Dict[str, npt.NDArray[np.float64]]:
        """One float64 array per probe, keyed like signals.csv's columns (PROBE_UNIT)."""
    @property
    def summary(self) -> Dict[str, Any]:
        """The dict that summary.json holds, without its `wav` object."""

class Graph:
    """A validated phonate graph: its source and its `set` assignments."""

    @staticmethod
    def load(path: _Path, set: Optional[Mapping[str, _SetValue]] = None) -> "Graph":
        """Loads and validates the .ron graph at `path`.

        `set` edits fields as --set does: a str is a RON value as written
        ('"my.csv"' for a file), a number, bool or list of numbers is that value.
        Raises GraphError with the CLI's located message.
        """
    @staticmethod
    def from_str(text: str, base_dir: Optional[_Path] = None, set: Optional[Mapping[str, _SetValue]] = None, name: str = "<string>") -> "Graph":
        """Loads a graph from RON text; relative paths in it resolve against `base_dir`."""
    @property
    def file(self) -> str:
        """The graph's file name as messages and summary["graph"] give it."""
    def run(
        self,
        duration_s: Optional[float] = None,
        sample_rate_hz: Optional[float] = None,
        controls: Optional[Mapping[str, Tuple[_Floats, _Floats]]] = None,
    ) -> RunResult:
        """Runs the graph in time (as `phonate run`); returns a RunResult.

        `controls`: {"NODE.FIELD": (t_s, values)}, linear between the points,
        held outside them. Releases the GIL; Ctrl-C raises KeyboardInterrupt.
        Raises GraphError (bad input) or SimulationError (a failed run).
        """
    def ac(
        self,
        f_max_hz: float = 5000.0,
        df_hz: float = 1.0,
        input: Optional[str] = None,
        output: Optional[str] = None,
        at: float = 0.0,
    ) -> Dict[str, Any]:
        """The AC analysis of `phonate ac`.

        Returns {"f_hz", "magnitude", "magnitude_db", "phase_rad"} (float64
        arrays) and "resonances": [{"f_hz", "bandwidth_hz"}, ...].
        """

def sweep(
    path: _Path,
    grid: Mapping[str, _Floats],
    jobs: Optional[int] = None,
    lanes: Union[str, int, None] = None,
    duration_s: Optional[float] = None,
    sample_rate_hz: Optional[float] = None,
    set: Optional[Mapping[str, _SetValue]] = None,
    controls: Optional[Mapping[str, Tuple[_Floats, _Floats]]] = None,
    shard: Optional[Tuple[int, int]] = None,
    progress: Optional[Callable[[int, int], None]] = None,
) -> List[Dict[str, Any]]:
    """Runs the graph over every combination of `grid` (first field slowest).

    Returns one dict per run in grid order, with the keys and values of a row
    of sweep.csv (None for an empty cell; "error" None or the message).
    `shard=(i, n)`: only the i-th (from 0) of n contiguous blocks of the grid.
    `lanes`: runs stepped together per thread ("auto", 1, 4 or 8, as
    `phonate sweep --lanes`); the rows do not depend on it.
    """

def nodes() -> List[Dict[str, Any]]:
    """Every registered node kind, as `phonate nodes --json` lists them."""

"""Sweep the two-mass glottis's tension Q and plot F0 against Q.

Ishizaka & Flanagan (1972, p. 1259) found F0 roughly proportional to Q; this
sweeps two_mass_a.ron over Q in parallel and prints (and, when matplotlib is
installed, plots) F0 and the open quotient against it.

    python python/examples/tension_sweep.py [--out f0_vs_q.png]
"""

import argparse
from pathlib import Path

import numpy as np

import phonate

GRAPH = Path(__file__).resolve().parents[2] / "graphs" / "two_mass_a.ron"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="f0_vs_q.png", help="the figure (PNG)")
    ap.add_argument("--duration-s", type=float, default=0.3)
    ap.add_argument("--jobs", type=int, default=None)
    a = ap.parse_args()
    q = np.linspace(0.8, 1.6, 9)
    rows = phonate.sweep(str(GRAPH), grid={"glottis.tension_q": q}, jobs=a.jobs, duration_s=a.duration_s)
    print("tension_q  f0_hz    open_quotient")
    for r in rows:
        f0, oq = r["voice.f0_hz"], r["voice.open_quotient"]
        print(f"{r['glottis.tension_q']:9.2f}  {f0 if f0 is not None else float('nan'):7.2f}  {oq if oq is not None else float('nan'):6.3f}  {r['error'] or ''}")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figure (pip install matplotlib)")
        return
    f0 = [np.nan if r["voice.f0_hz"] is None else r["voice.f0_hz"] for r in rows]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(q, f0, "o-")
    ax.set_xlabel("tension Q")
    ax.set_ylabel("F0 (Hz)")
    ax.set_title("two_mass_a: F0 against tension Q")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    print(f"-> {a.out}")


if __name__ == "__main__":
    main()

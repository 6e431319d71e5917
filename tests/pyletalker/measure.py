"""Runs pyLeTalker (PyPI pyletalker, GPL-2.0; called, not copied) for one
(act, ata, alc, lung pressure) point and prints F0, OQ and peak glottal flow
of the last 0.3 s as one JSON line. Usage:
  python measure.py ACT ATA ALC PL_DYN_CM2 [DURATION_S]
The measures are computed here the same way tests/tests/body_cover.rs computes
them for phonate (area autocorrelation, open fraction of the area, flow peak)."""
import json
import sys

import numpy as np
import letalker as lt


def measures(ag, ug, fs):
    ag = np.asarray(ag, float)
    ug = np.asarray(ug, float)
    finite = bool(np.all(np.isfinite(ag)) and np.all(np.isfinite(ug)))
    if not finite:
        return {"finite": False}
    x = ag - ag.mean()
    out = {"finite": True, "max_area_cm2": float(ag.max()), "peak_flow_cm3_s": float(ug.max())}
    # Oscillating: the area swings by more than 0.005 cm^2 (a tenth of a typical open area).
    if ag.max() - ag.min() < 5e-3:
        out["oscillating"] = False
        return out
    r = np.correlate(x, x, "full")[len(x) - 1:]
    lo = int(fs / 600)
    hi = int(fs / 50)
    lag = lo + int(np.argmax(r[lo:hi]))
    # Parabolic interpolation of the autocorrelation peak.
    a, b, c = r[lag - 1], r[lag], r[lag + 1]
    frac = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
    out["oscillating"] = bool(r[lag] > 0.5 * r[0])
    out["f0_hz"] = float(fs / (lag + frac))
    out["oq"] = float(np.mean(ag > 1e-6))
    return out


def main():
    act, ata, alc, pl = (float(v) for v in sys.argv[1:5])
    dur = float(sys.argv[5]) if len(sys.argv) > 5 else 0.6
    fs = lt.fs
    n = int(round(dur * fs))
    vf = lt.LeTalkerVocalFolds(act=act, ata=ata, alc=alc)
    with np.errstate(all="ignore"):
        _, res = lt.sim(n, vf, "aa", lungs=pl)
    r = res["vocalfolds"]
    tail = int(round(0.3 * fs))
    m = measures(r.glottal_area[-tail:] if hasattr(r, "glottal_area") else r.ag[-tail:], r.ug[-tail:], fs)
    m.update({"act": act, "ata": ata, "alc": alc, "pl_dyn_cm2": pl, "fs": fs, "pyletalker": getattr(lt, "__version__", "0.1.0")})
    print(json.dumps(m))


if __name__ == "__main__":
    main()

"""Prints pyLeTalker 0.1.0's driving forces (Titze 2002 appendix, as coded in
`LeTalkerVocalFolds.Runner.calc_forces`; called, not copied) at the states the
unit test `when_titze_2002_force_table_expect_pyletalker_values` of
crates/phonate-nodes/src/glottis/titze2002.rs checks, one case a line:
  xi1 xi2 f1 f2
at pyLeTalker's default geometry (act 0.2, ata 0.2, alc 0.5), A_e = 0.5625 cm²,
P_s = 7000 and P_e = 500 dyn/cm². Usage: python forces.py"""
import letalker as lt

R = lt.LeTalkerVocalFolds.Runner
vf = lt.LeTalkerVocalFolds()
L, T, zn, *_ = vf._set_geometry(1)
L, T, zn = (float(v.reshape(-1)[0]) for v in (L, T, zn))
print(f"L {L!r} T {T!r} zn {zn!r}")
for xi1, xi2 in [(0.05, 0.03), (0.02, 0.06), (0.05, 0.06), (0.03, -0.01), (0.01, -0.03), (-0.01, 0.03), (-0.03, 0.01), (-0.01, -0.02)]:
    f1, f2, _, _ = R.calc_forces(7000.0, 500.0, xi1, xi2, 0.5625, zn, L, T, lt.LeTalkerVocalFolds.delta)
    print(repr(xi1), repr(xi2), repr(float(f1)), repr(float(f2)))

"""The collision of cases/collision through lmp-dem, against build/bin/collision-<model>.

Same scene, same step, same events within the step, e_n, e_t and t_c measured the same way
(collision.hpp: the contact's start and end located exactly on the free flights around them).

Walton and the paper's model depend on positions only. LAMMPS's fix nve/sphere is the same
kick-drift-kick velocity Verlet as our engine, the spring increment uses the half-step velocities
in both, and the force law is the same header: the two runs agree to round-off (measured: e_n
bitwise, e_t 8e-16, t_c 1.5e-14 relative). Tolerance 1e-10: round-off cannot reach it, any
difference of model or kinematics would (a spring transported differently moves e_t by 1e-3).

The viscoelastic dashpot needs d(xi)/dt. A LAMMPS pair style sees only the half-step velocity
v(t + dt/2), which lags the positions by dt/2; our engine feeds the dashpot a predicted
v(t) + dt a(t), second order. The lag acts as an added mass -c dt/2 in the contact equation, so
(first order in dt, derived in src/lammps/README.md)
    t_c(LAMMPS) - t_c(ours) = -(c_n dt / 4)(1 - ln^2 e / pi^2) t_c,   c_n = -2 ln(e)/t_c,
checked to 2 %; e_n and e_t then differ by the added mass inside the contact plus the earlier
release, which changes where the release falls in its step: together 0.015 dt/t_c at e = 0.9
(measured 0.011 .. 0.015 dt/t_c over dt = t_c/100 .. t_c/800). Checked: |difference| <= 0.02
dt/t_c, and first order (halving dt halves it: ratio 0.4 .. 0.6). The normal ledger's
dissipated energy, closed contact included, likewise within 0.02 dt/t_c of the work in.

Pair collisions also run on 2 MPI ranks with each grain on its own rank (the contact is made
between an owned grain and a ghost): results must equal the 1-rank run to the same 1e-10.
"""
import math
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lmpdem as L

bindir = sys.argv[1]
root = tempfile.mkdtemp(prefix="lammps_collision_")


def both(model, name, ranks=(1,), **kw):
    c = L.Collision(model, **kw)
    base = os.path.join(root, name)
    native = L.run_native(bindir, "collision", model, c.native_args(), base + "_native")
    out = {}
    for r in ranks:
        wd = "%s_np%d" % (base, r)
        os.makedirs(wd, exist_ok=True)
        L.run_lammps(bindir, c.deck(wd, native["steps"] + 40, r), wd, r)
        out[r] = c.measure(wd)
    return c, native, out


def compare_exact(label, native, m):
    scale = {"e_n": 1.0, "e_t": 1.0, "t_c": native["t_c"],
             "normal_work_in": native["normal_work_in"], "normal_work_returned": native["normal_work_in"],
             "normal_dissipated": native["normal_work_in"],
             "tangential_work_in": max(native["tangential_work_in"], 1e-300),
             "tangential_dissipated": max(native["tangential_work_in"], 1e-300)}
    worst = max(abs(m[k] - native[k]) / scale[k] for k in scale)
    L.check(worst <= 1e-10, "%s: e_n %.9f e_t %.9f t_c %.9e s, ledgers; largest relative difference %.1e <= 1e-10"
            % (label, m["e_n"], m["e_t"], m["t_c"], worst))


for model in ["walton", "pournin"]:
    # A grazing impact (30 degrees, mu = 0.5) between two grains on 1 and 2 ranks...
    c, nat, m = both(model, model + "_pair", ranks=(1, 2), angle=30.0)
    compare_exact("%s pair, 1 rank" % model, nat, m[1])
    compare_exact("%s pair, 2 ranks" % model, nat, m[2])
    # ... and the sticky wall impact that measures e_t (Walton: mu = 1e3, see the README).
    c, nat, m = both(model, model + "_wall", wall=True, angle=30.0, mu=1e3 if model == "walton" else math.inf)
    compare_exact("%s wall (sticky)" % model, nat, m[1])

e, tc = 0.9, 1e-4
cn = -2.0 * math.log(e) / tc
bound = 0.02  # of dt/t_c
diffs = {}
for label, kw, ranks in [("pair", dict(angle=0.0), (1, 2)), ("wall", dict(angle=30.0, wall=True, mu=math.inf), (1,))]:
    for ratio in (200.0, 400.0):
        c, nat, m = both("viscoelastic", "visco_%s_%d" % (label, ratio), ranks=ranks if ratio == 200.0 else (1,),
                         dt_ratio=ratio, **kw)
        dt = c.dt
        pred = -(cn * dt / 4.0) * (1.0 - math.log(e) ** 2 / math.pi ** 2) * tc
        d_tc = m[1]["t_c"] - nat["t_c"]
        L.check(abs(d_tc - pred) <= 0.02 * abs(pred),
                "viscoelastic %s dt = t_c/%d: t_c(LAMMPS) - t_c(ours) = %.4e s, predicted %.4e s (2 %%)"
                % (label, ratio, d_tc, pred))
        for key in (["e_n"] + (["e_t"] if label == "wall" else [])):
            d = m[1][key] - nat[key]
            diffs[(label, key, ratio)] = d
            L.check(abs(d) <= bound * dt / tc, "viscoelastic %s dt = t_c/%d: %s(LAMMPS) - %s(ours) = %.3e = %.4f dt/t_c, "
                    "|.| <= %.2f dt/t_c" % (label, ratio, key, key, d, d * tc / dt, bound))
        # The ledgers, closed contact included (its last piece ends at the closing rate): the
        # dissipated share 1 - e_n^2 moves by 2 e_n times e_n's difference, <= 0.027 dt/t_c;
        # measured 0.0046 (t_c/200) and 0.0068 (t_c/400) dt/t_c of the work in, pair and wall.
        # A closing rate of the wrong sign moves it by 0.10 dt/t_c.
        d = (m[1]["normal_dissipated"] - nat["normal_dissipated"]) / nat["normal_work_in"]
        L.check(abs(d) <= bound * dt / tc, "viscoelastic %s dt = t_c/%d: dissipated(LAMMPS) - dissipated(ours) = %.3e of "
                "the work in = %.4f dt/t_c, |.| <= %.2f dt/t_c" % (label, ratio, d, d * tc / dt, bound))
        if 2 in m:
            same = all(abs(m[2][k] - m[1][k]) <= 1e-10 * max(abs(m[1][k]), 1e-300) for k in m[1])
            L.check(same, "viscoelastic %s on 2 ranks equals 1 rank to 1e-10" % label)
for (label, key, ratio), d in diffs.items():
    if ratio == 400.0:
        q = d / diffs[(label, key, 200.0)]
        L.check(0.4 <= q <= 0.6, "viscoelastic %s %s: the difference is first order (dt/2 gives %.3f of it)" % (label, key, q))
L.finish(root, "all collision checks passed")

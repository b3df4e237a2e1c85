"""The bead column of cases/column through lmp-dem (the pair style and the wall fix), against
build/bin/column-<model>: epsilon, and each contact's work in, work returned and dissipated
energy (the paper's ledger, Sec. VI) read from compute dem/atom (atom k is grain 2 of contact k).

Walton and the paper's model: the same integrator and the same model code (see
test_collision.py), so the runs agree to round-off; tolerance 1e-10 of the initial kinetic
energy (measured: epsilon bitwise, contacts 3e-16). The dense column (l_i = 0) puts every bead in
several contacts at once; l_i = 2e-5 m gives separate collisions; both run on 1 rank, l_i = 0 also
on 2 ranks split along the column (contacts between owned beads and ghosts).

Viscoelastic: the half-step dashpot of LAMMPS (test_collision.py) changes each collision's
restitution by at most 0.02 dt/t_c; we require |epsilon(LAMMPS) - epsilon(ours)| <= 0.02 dt/t_c
and each contact's dissipation to the same fraction of the initial kinetic energy (measured at
dt = t_c/200: 1.0e-5 and 3.9e-5), and that the difference is first order (dt/2: 0.3 .. 0.7 of it;
measured 0.62). Only l_i = 0: with a gap the order of the collisions in the viscoelastic column
changes with dt itself (the native run at t_c/400 is not twice as many steps as at t_c/200), so
a comparison at one dt says nothing about the model.
"""
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lmpdem as L

bindir = sys.argv[1]
root = tempfile.mkdtemp(prefix="lammps_column_")


def both(model, name, ranks=(1,), **kw):
    c = L.Column(model, **kw)
    base = os.path.join(root, name)
    native = L.run_native(bindir, "column", model, c.native_args(), base + "_native")
    out = {}
    for r in ranks:
        wd = "%s_np%d" % (base, r)
        os.makedirs(wd, exist_ok=True)
        L.run_lammps(bindir, c.deck(wd, native["steps"] + 100, r), wd, r)
        out[r] = c.measure(wd)
    return c, native, out


def differences(native, m):
    ke = m["ke_initial"]
    d_eps = m["epsilon"] - native["epsilon"]
    d_contacts = max(max(abs(a[k] - b[k]) for k in ("work_in", "work_returned", "dissipated"))
                     for a, b in zip(m["contacts"], native["contacts"])) / ke
    d_dissipated = max(abs(a["dissipated"] - b["dissipated"]) for a, b in zip(m["contacts"], native["contacts"])) / ke
    return d_eps, d_contacts, d_dissipated


for model in ["walton", "pournin"]:
    for gap, ranks in [(0.0, (1, 2)), (2e-5, (1,))]:
        c, nat, m = both(model, "%s_%g" % (model, gap), ranks=ranks, gap=gap)
        for r in ranks:
            d_eps, d_c, _ = differences(nat, m[r])
            L.check(abs(d_eps) <= 1e-10 and d_c <= 1e-10,
                    "%s column l_i = %g, %d rank(s): epsilon %.12f (ours %.12f), contacts' ledgers within %.1e of KE_i (<= 1e-10)"
                    % (model, gap, r, m[r]["epsilon"], nat["epsilon"], d_c))

d = {}
for ratio in (200.0, 400.0):
    c, nat, m = both("viscoelastic", "visco_%d" % ratio, ranks=(1, 2) if ratio == 200.0 else (1,), dt_ratio=ratio)
    tol = 0.02 / ratio
    for r in m:
        d_eps, _, d_diss = differences(nat, m[r])
        d[(ratio, r)] = d_eps
        L.check(abs(d_eps) <= tol and d_diss <= tol,
                "viscoelastic column l_i = 0, dt = t_c/%d, %d rank(s): epsilon %.8f (ours %.8f), difference %.2e, "
                "contacts' dissipation within %.1e of KE_i (both <= 0.02 dt/t_c = %.1e)"
                % (ratio, r, m[r]["epsilon"], nat["epsilon"], d_eps, d_diss, tol))
L.check(abs(d[(200.0, 2)] - d[(200.0, 1)]) <= 1e-10, "viscoelastic column: 2 ranks equal 1 rank to 1e-10")
q = d[(400.0, 1)] / d[(200.0, 1)]
L.check(0.3 <= q <= 0.7, "viscoelastic column: the difference is first order (dt/2 gives %.2f of it)" % q)
L.finish(root, "all column checks passed")

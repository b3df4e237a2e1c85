"""A contact keeps its state when its grains change MPI rank in the middle of it.

Contacts drift at 10 m/s across the boundary x = 0 between 2 ranks (processors 2 1 1) while
they last, each with normal and tangential loading (grazing, sliding at mu = 0.3):
  A      grains 1-2, line of centres along y: both grains migrate at the same rebuild;
  B1-B4  line of centres along x: one grain crosses into the other's rank, so the contact goes
         from owned/ghost to owned/owned (four variants, see below);
  W      grain 5 against a wall (fix dem/wall), the wall record travels with the grain.
  C      grains 20-21 stay on their ranks and slide past each other, so LAMMPS lists the pair
         from the other rank after half the contact.
Neighbour lists are rebuilt every step (check no), so records move at every step. The same deck
runs on 1 rank. Checked: (1) on 2 ranks each contact is open before, during and
after the step at which one of its grains changes rank (dump custom `proc`); (2) every row of
compute dem/contacts (ids, overlap, forces, release overlap, the ledgers, the branch) is the same
at every step on 1 and 2 ranks, to 1e-12 relative (measured: bitwise). A record lost in
migration restarts as a fresh contact at a finite overlap (the paper's model reloads at k(1) and
forgets E, the viscoelastic spring restarts at zero), which changes the rows at once.
"""
import math
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lmpdem as L

bindir = sys.argv[1]
root = tempfile.mkdtemp(prefix="lammps_migration_")

R, density, t_c = 0.005, 2500.0, 1e-4
dt = t_c / 200
drift, v_rel = 10.0, 0.1
t_touch = 0.25 * t_c
t_cross = t_touch + 0.5 * t_c  # the grains cross x = 0 half-way through their contact
s = 0.5 * v_rel * t_touch      # each grain's distance to first touch
x0 = -drift * t_cross
zero = [0.0, 0.0, 0.0]
atoms = [
    (1, 2 * R, density, [x0, -R - s, 0.0], [drift, 0.5 * v_rel, 0.02], zero),
    (2, 2 * R, density, [x0, R + s, 0.0], [drift, -0.5 * v_rel, -0.02], zero),
    (5, 2 * R, density, [x0, 6 * R, -4 * R + R + 2 * s], [drift, 0.02, -v_rel], zero),
]
# Contacts B: line of centres along x (tilted by dz), drifting along +x or -x; the leading grain
# sits on the far rank throughout, the trailing one crosses x = 0 at t_cross. Which rank computes
# a pair across the boundary (and so holds its record before the crossing) depends on which grain
# LAMMPS's half list puts "above" the other: the four variants cover both ranks and both
# directions, so a record sometimes has to reach the migrating grain's owner through the ghost
# chain (reverse communication) and sometimes travel with it.
B = []
for k, (sign, dz) in enumerate([(1, 0.2 * R), (1, -0.2 * R), (-1, 0.2 * R), (-1, -0.2 * R)]):
    y = 12 * R + 4 * R * k
    i = 10 + 2 * k
    lead, trail = i + 1, i
    xt = sign * (x0 - s)  # the trailing grain reaches x = 0 at t_cross
    atoms.append((trail, 2 * R, density, [xt, y, 4 * R - 0.5 * dz], [sign * (drift + 0.5 * v_rel), 0.01, 0.0], zero))
    atoms.append((lead, 2 * R, density, [xt + sign * math.sqrt((2 * R + 2 * s) ** 2 - dz ** 2), y, 4 * R + 0.5 * dz], [sign * (drift - 0.5 * v_rel), -0.01, 0.0], zero))
    B.append(((trail, lead), "B%d (grain %d joins grain %d, drift %s, tilt %+.1f R)" % (k + 1, trail, lead, "+x" if sign > 0 else "-x", dz / R)))
# Contact C: grains 20 (x < 0) and 21 (x > 0) stay on their ranks and slide past each other along
# z across the edge of a neighbour bin: LAMMPS's half list (newton on) holds a pair across ranks
# on the rank of the grain in the lower bin, so after the crossing the pair is listed from the
# other rank, whose grain has the record only if the ghost chain brought it. Bins: the box edge
# plus multiples of box / n, n = int(box / (cutoff / 2)) (NBinStandard; the "bins = .." of the
# log rounds up instead), cutoff = 2R + skin. The test checks from per-rank dumps that the pair did change rank.
skin, box = 0.1 * R, (-0.05, 0.05)
nbin = int((box[1] - box[0]) / (0.5 * (2 * R + skin)))
edge = box[0] + (nbin // 2) * (box[1] - box[0]) / nbin
u = 0.5
t_mid = t_touch + 0.5 * t_c
h = u * t_mid
X0 = v_rel * t_touch + math.sqrt(4 * R * R - (2 * u * (t_mid - t_touch)) ** 2)
atoms.append((20, 2 * R, density, [-0.5 * X0, -6 * R, edge - h], [0.5 * v_rel, 0.0, u], zero))
atoms.append((21, 2 * R, density, [0.5 * X0, -6 * R, edge + h], [-0.5 * v_rel, 0.0, -u], zero))


def deck(model, ranks):
    procs = "processors 2 1 1\n" if ranks > 1 else ""
    spec = "e_n 0.9 e_t 0.7 t_c %r mu 0.3 alpha 0.5 alpha_t 0.4" % t_c
    return f"""units si
atom_style sphere
atom_modify map array
boundary f f f
newton on
{procs}comm_modify vel yes
read_data grains.data
pair_style dem/{model}
pair_coeff * * {spec}
fix wall all dem/wall/{model} zplane {-4 * R!r} NULL {spec}
neighbor {skin!r} bin
neigh_modify delay 0 every 1 check no
timestep {dt!r}
fix integrate all nve/sphere
compute contacts all dem/contacts
dump grains all custom 1 grains.txt id proc x y z
dump_modify grains format float %.17g sort id
dump contacts all local 1 contacts.txt c_contacts[*]
dump perrank all local 1 rank%.txt c_contacts[1] c_contacts[2]
dump_modify contacts format float %.17g
thermo 100
run 400
"""


for model in ["pournin", "viscoelastic", "walton"]:
    runs = {}
    for ranks in (1, 2):
        wd = os.path.join(root, "%s_np%d" % (model, ranks))
        os.makedirs(wd, exist_ok=True)
        L.data_file(atoms, ([-0.05, -0.05, -0.05], [0.05, 0.15, 0.05]), os.path.join(wd, "grains.data"))
        L.run_lammps(bindir, deck(model, ranks), wd, ranks)
        runs[ranks] = (L.read_dump(os.path.join(wd, "grains.txt")), L.read_dump(os.path.join(wd, "contacts.txt")))

    grains, contacts = runs[2]
    open_at = [{(int(r[0]), int(r[1])) for r in rows} for _, _, rows in contacts]
    owner, moved = {}, {}
    for n, (_, _, rows) in enumerate(grains):
        for r in rows:
            i, p = int(r[0]), int(r[1])
            if i in owner and owner[i] != p:
                moved.setdefault(i, []).append(n)
            owner[i] = p
    for pair, name in [((1, 2), "A (both grains migrate)"), ((0, 5), "W (grain 5 on the wall)")] + B:
        steps = [n for i in pair if i in moved for n in moved[i]]
        mid = [n for n in steps if all(pair in open_at[k] for k in (n - 1, n, n + 1))]
        L.check(bool(mid), "%s contact %s: a grain changes rank at step(s) %s while the contact is open (open for %d steps)"
                % (model, name, steps, sum(pair in o for o in open_at)))

    wd = os.path.join(root, "%s_np2" % model)
    ranks_of_c = set()
    for r in (0, 1):  # per-rank local dumps (rank%.txt); rows are "id1 id2"
        with open(os.path.join(wd, "rank%d.txt" % r)) as f:
            if any(line.split() == ["20", "21"] for line in f):
                ranks_of_c.add(r)
    L.check(ranks_of_c == {0, 1}, "%s contact C (grains 20-21 slide past each other): listed by rank 0, then by rank 1" % model)
    worst, rows_compared = 0.0, 0
    for (s1, _, a), (s2, _, b) in zip(runs[1][1], runs[2][1]):
        a, b = sorted(a), sorted(b)
        if len(a) != len(b):
            L.fail("%s: step %d has %d contacts on 1 rank, %d on 2" % (model, s1, len(a), len(b)))
        for x, y in zip(a, b):
            rows_compared += 1
            for p, q in zip(x, y):
                if p != q:
                    worst = max(worst, abs(p - q) / max(abs(p), abs(q)))
    L.check(worst <= 1e-12, "%s: %d contact rows (15 columns each) equal on 1 and 2 ranks at every step: largest relative difference %.1e <= 1e-12"
            % (model, rows_compared, worst))
L.finish(root, "all migration checks passed")

"""A 3D frictional bed on 1 and 2 MPI ranks: the same contacts, the same energy dissipated.

512 grains (d = 1 mm, the benchmark's material) on a cubic lattice, neighbours overlapping by
0.5 micrometre, periodic in x and y, on a floor (fix dem/wall), under gravity, with random
velocities (0.05 m/s) and spins (100 rad/s) and a common drift of 1 m/s along x: a network of
frictional contacts (mu = 0.5) that slides over the floor and through the rank boundaries
(processors 2 1 1: two boundaries, one of them periodic).

Same deck, same data on 1 and 2 ranks. Only the order in which a grain's contact forces are
summed differs (LAMMPS lists pairs by rank and bin), a round-off difference that the collisions
of a dense bed amplify. Over 1000 steps (2 ms, 20 contact durations) we require: the same
number of contacts (pairs and wall) at every output, the same set of contacts at the end, and the
total work in and dissipated energy (normal and tangential) equal to 1e-9 relative (measured:
1e-13 .. 1e-12). A history dropped when a grain migrates (planted in pack_exchange) changes the
number of contacts within the first 250 steps. (Records that must reach a migrating grain's owner
through the ghost chain are rare in a bed, since the grain that holds a record is usually the one
LAMMPS lists next; test_migration.py builds that case on purpose.)
"""
import os
import random
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lmpdem as L

bindir = sys.argv[1]
root = tempfile.mkdtemp(prefix="lammps_bed_")
d, density, n = 1e-3, 2500.0, 8
spacing = 0.9995 * d  # neighbours overlap by 0.5 micrometre: a contact network from the start
drift = 1.0            # m/s along x: the bed slides over the floor and through the rank boundaries
rng = random.Random(11)
atoms = []
for k in range(n):
    for j in range(n):
        for i in range(n):
            x = [(i + 0.5) * spacing, (j + 0.5) * spacing, 0.5 * spacing + k * spacing]
            v = [drift + rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05)]
            w = [rng.uniform(-100.0, 100.0) for _ in range(3)]
            atoms.append((len(atoms) + 1, d, density, x, v, w))
L_xy = n * spacing
box = ([0.0, 0.0, 0.0], [L_xy, L_xy, 3 * n * spacing])
steps, every = 1000, 250


def deck(model, ranks):
    procs = "processors 2 1 1\n" if ranks > 1 else ""
    spec = "e_n 0.9 e_t 0.9 t_c 1e-4 mu 0.5 alpha 0.5"
    return f"""units si
atom_style sphere
atom_modify map array
boundary p p f
newton on
{procs}comm_modify vel yes
read_data bed.data
pair_style dem/{model}
pair_coeff * * {spec}
fix floor all dem/wall/{model} zplane 0.0 NULL {spec}
fix gravity all gravity 9.81 vector 0 0 -1
neighbor 1e-4 bin
neigh_modify delay 0 every 1 check yes
timestep 2e-6
fix integrate all nve/sphere
compute energy all dem/energy
compute contacts all dem/contacts
thermo_style custom step c_energy[*]
thermo_modify format float %.17g
thermo {every}
dump ranks all custom 50 ranks.txt id proc
dump_modify ranks sort id
dump contacts all local {steps} contacts.txt c_contacts[1] c_contacts[2]
run {steps}
"""


for model in ["pournin", "viscoelastic", "walton"]:
    out = {}
    for ranks in (1, 2):
        wd = os.path.join(root, "%s_np%d" % (model, ranks))
        os.makedirs(wd, exist_ok=True)
        L.data_file(atoms, box, os.path.join(wd, "bed.data"))
        L.run_lammps(bindir, deck(model, ranks), wd, ranks)
        thermo = L.read_thermo(os.path.join(wd, "screen.txt"))
        final = L.read_dump(os.path.join(wd, "contacts.txt"))[-1][2]
        out[ranks] = (thermo, sorted((int(r[0]), int(r[1])) for r in final), wd)
    (t1, c1, _), (t2, c2, wd2) = out[1], out[2]
    counts1 = [(r["c_energy[1]"], r["c_energy[2]"]) for r in t1]
    counts2 = [(r["c_energy[1]"], r["c_energy[2]"]) for r in t2]
    L.check(counts1 == counts2 and len(counts1) == steps // every + 1,
            "%s bed: the same numbers of pair and wall contacts at every output on 1 and 2 ranks (last: %d pairs, %d on the floor)"
            % (model, counts1[-1][0], counts1[-1][1]))
    L.check(c1 == c2, "%s bed: the same %d contacts (ids) at the end" % (model, len(c1)))
    migrations = 0
    frames = L.read_dump(os.path.join(wd2, "ranks.txt"))
    for a, b in zip(frames, frames[1:]):
        migrations += sum(1 for p, q in zip(a[2], b[2]) if p[1] != q[1])
    L.check(migrations >= 100, "%s bed: %d rank changes of grains in the 2-rank run" % (model, migrations))
    worst = 0.0
    for key in ("c_energy[3]", "c_energy[6]", "c_energy[7]", "c_energy[10]", "c_energy[11]"):
        a, b = t1[-1][key], t2[-1][key]
        worst = max(worst, abs(a - b) / abs(a))
    L.check(worst <= 1e-9, "%s bed: dissipated %.9e J (normal %.4e, tangential %.4e) on 1 rank; work in and dissipated equal on 2 ranks to %.1e (<= 1e-9)"
            % (model, t1[-1]["c_energy[11]"], t1[-1]["c_energy[6]"], t1[-1]["c_energy[10]"], worst))

# A deck may split a run: each `run` sets up again and LAMMPS recomputes the forces where the last
# run ended. The paper's model takes a one-ulp change of a spring for a reversal, so the styles
# re-apply the last force there instead (src/lammps/contact.hpp). 3 x 100 steps = 300 steps:
for model in ["pournin", "viscoelastic"]:
    res = []
    for split in (False, True):
        wd = os.path.join(root, "%s_split%d" % (model, split))
        os.makedirs(wd, exist_ok=True)
        L.data_file(atoms, box, os.path.join(wd, "bed.data"))
        text = deck(model, 1).replace("run %d" % steps, "run 100\nrun 100\nrun 100" if split else "run 300")
        text = text.replace("thermo %d" % every, "thermo 100")
        L.run_lammps(bindir, "\n".join(l for l in text.splitlines() if not l.startswith("dump")), wd, 1)
        res.append([r for r in L.read_thermo(os.path.join(wd, "screen.txt")) if r["Step"] == 300][-1])
    worst = max(abs(res[0][k] - res[1][k]) / max(abs(res[0][k]), 1e-300) for k in res[0] if k != "Step")
    L.check(res[0]["c_energy[1]"] == res[1]["c_energy[1]"] and worst <= 1e-12,
            "%s bed: run 100 three times = run 300 (%d contacts, energies to %.1e <= 1e-12)" % (model, res[0]["c_energy[1]"], worst))
L.finish(root, "all bed checks passed")

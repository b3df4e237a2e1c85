"""Bad deck input gives LAMMPS's usual one-line error ("ERROR: ... (file:line)", then LAMMPS's
"Last command:" line) and a non-zero exit status: never a crash, never a run. The calibration
errors are the models' own (models/*.hpp), with the keyword names of the deck."""
import os
import re
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lmpdem as L

bindir = sys.argv[1]
root = tempfile.mkdtemp(prefix="lammps_bad_input_")


def deck(pair="pair_style dem/pournin", coeff="pair_coeff * * e_n 0.9 t_c 1e-4 alpha 0.5", wall="",
         comm="comm_modify vel yes", timestep="timestep 5e-7", speed=0.1):
    return f"""units si
atom_style sphere
atom_modify map array
boundary f f f
{comm}
region box block -0.05 0.05 -0.05 0.05 -0.05 0.05
create_box 1 box
create_atoms 1 single 0.0 0.0 0.0 units box
create_atoms 1 single 0.01001 0.0 0.0 units box
set atom * diameter 0.01 density 2500
velocity all set {speed} 0 0 units box
set atom 2 vx {-speed}
{pair}
{coeff}
{wall}
neighbor 0.0005 bin
{timestep}
fix integrate all nve/sphere
run 2000
"""


cases = [
    ("unknown model keyword", deck(coeff="pair_coeff * * e_n 0.9 stiffness 1e5"),
     r"ERROR: pair_coeff dem/pournin: unknown keyword 'stiffness': allowed e_n, e_t, t_c, mu, alpha, alpha_t"),
    ("alpha beyond its bound e_n^2", deck(coeff="pair_coeff * * e_n 0.9 alpha 0.9"),
     r"ERROR: pair_coeff dem/pournin: alpha = 0.9 is out of range: allowed 0 < alpha <= e_n\^2 = 0.81"),
    ("alpha_t beyond e_t^2", deck(coeff="pair_coeff * * e_n 0.9 e_t 0.5 alpha 0.5"),
     r"ERROR: pair_coeff dem/pournin: alpha_t = 0.5 is out of range: allowed 0 < alpha_t <= e_t\^2 = 0.25"),
    ("e_n above 1", deck(pair="pair_style dem/viscoelastic", coeff="pair_coeff * * e_n 1.5"),
     r"ERROR: pair_coeff dem/viscoelastic: e_n = 1.5 is out of range: allowed 0 < e_n <= 1"),
    ("negative t_c", deck(pair="pair_style dem/walton", coeff="pair_coeff * * t_c -1e-4"),
     r"ERROR: pair_coeff dem/walton: t_c = -0.0001 is out of range"),
    ("not a number", deck(coeff="pair_coeff * * e_n 0.9 t_c fast"),
     r"ERROR: pair_coeff dem/pournin: t_c = 'fast' is not a number"),
    ("keyword without value", deck(coeff="pair_coeff * * e_n 0.9 t_c"),
     r"ERROR: pair_coeff dem/pournin: keyword t_c has no value"),
    ("pair_style arguments", deck(pair="pair_style dem/pournin 0.9"),
     r"ERROR: pair_style dem/pournin takes no arguments"),
    ("wall alpha beyond its bound", deck(wall="fix floor all dem/wall/pournin xplane -0.04 NULL e_n 0.8 alpha 0.7"),
     r"ERROR: fix dem/wall/pournin: alpha = 0.7 is out of range: allowed 0 < alpha <= e_n\^2 = 0.64"),
    ("wall style", deck(wall="fix floor all dem/wall/pournin cylinder 0.01 NULL"),
     r"ERROR: fix dem/wall/pournin: unknown wall 'cylinder': allowed xplane, yplane, zplane"),
    ("time step beyond omega dt = 0.3", deck(timestep="timestep 2e-5"),
     r"ERROR: pair dem/pournin \(types 1 1\): timestep = 2e-05 is out of range: allowed 0 < dt <= "),
    ("no ghost velocities", deck(comm=""),
     r"ERROR: pair dem/pournin needs ghost velocities: comm_modify vel yes"),
    ("time step beyond the scene bound (14 equal neighbours and 3 walls)", deck(timestep="timestep 7e-6"),
     r"ERROR: pair dem/pournin \(types 1 1\): timestep = 7e-06 is out of range: allowed dt <= 6\.75\d*e-06 s, half the "
     r"stability limit of the scene's stiffest mode \(a grain load of 17 contacts, 14 neighbours"),
    ("grains through each other", deck(coeff="pair_coeff * * e_n 0.9 t_c 1e-2 alpha 0.5", timestep="timestep 5e-5", speed=20.0),
     r"ERROR on proc 0: pair dem/pournin: at step \d+ grains 1 and 2 overlap by .*go through each other"),
]

for ranks in (1, 2):
    for name, text, pattern in (cases if ranks == 1 else [cases[1], cases[8]]):
        wd = os.path.join(root, "%s_np%d" % (re.sub(r"\W+", "_", name), ranks))
        p = L.run_lammps(bindir, text, wd, ranks, expect_ok=False)
        screen = open(os.path.join(wd, "screen.txt")).read() if os.path.exists(os.path.join(wd, "screen.txt")) else ""
        lines = (screen + p.stdout + p.stderr).splitlines()
        errors = [l for l in lines if l.startswith("ERROR")]
        crashed = [l for l in lines if re.search(r"Segmentation|terminate called|core dumped|Floating point|Bus error", l)]
        ran = any(l.startswith("Loop time") for l in lines)
        ok = (p.returncode != 0 and len(errors) == 1 and re.match(pattern, errors[0]) is not None
              and not crashed and not ran)
        L.check(ok, "%s (%d rank%s): exit %d, %s" % (name, ranks, "s" if ranks > 1 else "", p.returncode,
                                                       errors[0] if errors else "no ERROR line: " + " | ".join(lines[-5:])))
L.finish(root, "all bad-input checks passed")

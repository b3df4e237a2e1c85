"""Follow one contact through all frames of a DEM run and plot its force-overlap path.

    xvfb-run -a pvbatch paraview/force_overlap.py OUTDIR --i I --j J [--png FILE] [--csv FILE]
    xvfb-run -a pvbatch paraview/force_overlap.py OUTDIR --i I --wall W [--png FILE] [--csv FILE]

Grain-grain contact: cells with particle_i == I and particle_j == J (either order).
Wall contact: wall == W, particle_i == I, particle_j == -1. Writes a CSV (frame, time,
overlap, force, branch if the model has one) and a PNG of normal_force against
normal_overlap, defaults OUTDIR/contact_I_J.{csv,png} or OUTDIR/contact_I_wW.{csv,png}.
The path is only as fine as the VTK output: a contact lasts a few hundred steps, so use a
small --vtk-every to see it as a curve.
"""
import argparse
import csv
import os
import sys

sys.dont_write_bytecode = True  # keep the source tree free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import dem_pipeline as dp  # noqa: E402
from paraview import servermanager as sm  # noqa: E402
from paraview import simple as pv  # noqa: E402
from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: E402


def cell_array(data, name):
    a = data.GetCellData().GetArray(name)
    return None if a is None else vtk_to_numpy(a)


def branch_names(data):
    """{code: name} from the 'branch_legend' field data string, e.g. '0 none, 1 loading'."""
    a = data.GetFieldData().GetAbstractArray("branch_legend")
    if a is None or a.GetNumberOfValues() == 0:
        return {}
    names = {}
    for item in a.GetValue(0).split(","):
        code, _, name = item.strip().partition(" ")
        if code.isdigit():
            names[int(code)] = name
    return names


def follow(reader, i, j, wall):
    """Rows (frame, t, overlap, force, branch or None) for the frames holding the contact."""
    rows, legend, has_branch = [], {}, False
    for k, t in enumerate(dp.timesteps(reader)):
        reader.UpdatePipeline(t)
        data = sm.Fetch(reader)  # the frame at time t, as a local vtkUnstructuredGrid
        if data is None or data.GetNumberOfCells() == 0:
            continue
        pi, pj, w = (cell_array(data, n) for n in ("particle_i", "particle_j", "wall"))
        if pi is None or pj is None:
            dp.fail("contacts stream has no particle_i/particle_j cell data")
        if wall is None:
            hit = ((pi == i) & (pj == j)) | ((pi == j) & (pj == i))
        else:
            hit = (pi == i) & (pj == -1) & (w == wall)
        idx = hit.nonzero()[0]
        if len(idx) == 0:
            continue
        if len(idx) > 1:
            print("warning: frame %d holds %d matching contacts; the first is used" % (k, len(idx)))
        c = idx[0]
        branch = cell_array(data, "branch")
        has_branch = has_branch or branch is not None
        legend = legend or branch_names(data)
        rows.append((k, t, float(cell_array(data, "normal_overlap")[c]),
                     float(cell_array(data, "normal_force")[c]),
                     None if branch is None else int(branch[c])))
    return rows, legend, has_branch


def plot(rows, legend, has_branch, label, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5), dpi=100)
    # Join only consecutive frames: a gap means the contact opened in between.
    seg = [rows[0]]
    for prev, row in zip(rows, rows[1:]):
        if row[0] != prev[0] + 1:
            ax.plot([r[2] * 1e6 for r in seg], [r[3] for r in seg], "-", color="0.5", lw=1)
            seg = []
        seg.append(row)
    ax.plot([r[2] * 1e6 for r in seg], [r[3] for r in seg], "-", color="0.5", lw=1)
    if has_branch:
        cmap = plt.get_cmap("tab10")
        for b in sorted({r[4] for r in rows}):
            pts = [r for r in rows if r[4] == b]
            ax.plot([r[2] * 1e6 for r in pts], [r[3] for r in pts], "o", ms=4, color=cmap(b % 10),
                    label="%d %s" % (b, legend.get(b, "")))
        ax.legend(title="branch", fontsize=8)
    else:
        ax.plot([r[2] * 1e6 for r in rows], [r[3] for r in rows], "o", ms=4, color="C0")
    ax.plot(rows[0][2] * 1e6, rows[0][3], "k^", ms=8, mfc="none", label="_start")
    ax.set_xlabel("normal overlap (µm)")
    ax.set_ylabel("normal force (N)")
    ax.set_title("%s: %d frames, t = %.4g to %.4g ms"
                 % (label, len(rows), rows[0][1] * 1e3, rows[-1][1] * 1e3))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("outdir", help="the case's --out folder (holding vtk/)")
    ap.add_argument("--i", type=int, required=True, help="grain id particle_i")
    ap.add_argument("--j", type=int, help="other grain id (grain-grain contact)")
    ap.add_argument("--wall", type=int, help="wall index (wall contact of grain I)")
    ap.add_argument("--png")
    ap.add_argument("--csv")
    a = ap.parse_args()
    if (a.j is None) == (a.wall is None):
        dp.fail("give exactly one of --j J (grain-grain) or --wall W (grain-wall)")

    path = os.path.join(a.outdir, "vtk", "contacts.pvd")
    if not os.path.isdir(os.path.join(a.outdir, "vtk")):
        dp.fail("%s does not exist (run a case with --vtk-every N --out %s)"
                % (os.path.join(a.outdir, "vtk"), a.outdir))
    if not os.path.isfile(path):
        dp.fail("%s is missing" % path)
    reader = pv.PVDReader(FileName=path)

    tag = "%d_%d" % (a.i, a.j) if a.wall is None else "%d_w%d" % (a.i, a.wall)
    label = ("contact %d-%d" % (a.i, a.j) if a.wall is None
             else "contact grain %d - wall %d" % (a.i, a.wall))
    rows, legend, has_branch = follow(reader, a.i, a.j, a.wall)
    nframes = len(dp.timesteps(reader))
    if not rows:
        dp.fail("%s does not occur in any of the %d frames of %s" % (label, nframes, path))

    out_csv = a.csv or os.path.join(a.outdir, "contact_%s.csv" % tag)
    out_png = a.png or os.path.join(a.outdir, "contact_%s.png" % tag)
    with open(out_csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frame", "time_s", "overlap_m", "force_N"] + (["branch"] if has_branch else []))
        for k, t, d, fn, b in rows:
            w.writerow([k, repr(t), repr(d), repr(fn)] + ([b] if has_branch else []))
    plot(rows, legend, has_branch, label, out_png)
    print("%s: in %d of %d frames, force up to %.4g N, overlap up to %.4g m -> %s, %s"
          % (label, len(rows), nframes, max(r[3] for r in rows), max(r[2] for r in rows),
             out_csv, out_png))


if __name__ == "__main__":
    main()

"""Write a ParaView state (.pvsm) with the render.py pipeline, for interactive use.

    cd REPO && xvfb-run -a pvbatch paraview/make_state.py [OUTDIR] [--state FILE]

OUTDIR (default out/column) is written into the state exactly as given, so a relative
OUTDIR gives relative file names (out/column/vtk/particles.pvd ...), which ParaView resolves
against the directory it is started from: `paraview --state=paraview/column.pvsm` from the
repository root. Colour ranges and camera come from the data in OUTDIR at generation time.
"""
import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # keep the source tree free of __pycache__
sys.path.insert(0, HERE)
import dem_pipeline as dp  # noqa: E402
from paraview import simple as pv  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("outdir", nargs="?", default="out/column",
                    help="the case's --out folder, relative to where ParaView will be "
                         "started (default out/column)")
    ap.add_argument("--state", default=os.path.join(HERE, "column.pvsm"),
                    help="state file to write (default paraview/column.pvsm)")
    ap.add_argument("--size", type=int, nargs=2, default=[1000, 750], metavar=("W", "H"))
    ap.add_argument("--color", choices=sorted(dp.GRAIN_COLOURS), default="speed")
    a = ap.parse_args()
    if os.path.isabs(a.outdir):
        print("note: %s is absolute; the state will only work where that path exists"
              % a.outdir)

    _, st, view, scene = dp.setup(a.outdir, a.size, a.color)
    # Open on the frame with the most contacts (the earliest of them), so there is
    # something to see before pressing play.
    k = max(range(len(st["times"])), key=lambda i: (st["ncontacts"][i], -i))
    dp.show_time(view, scene, st["times"][k])
    pv.SaveState(a.state)
    print("state -> %s (data %s/vtk, %d frames, opens on frame %d)"
          % (a.state, a.outdir, len(st["times"]), k))


if __name__ == "__main__":
    main()

"""Render one frame of a DEM run's ParaView output to a PNG, headless.

    xvfb-run -a pvbatch paraview/render.py OUTDIR [--frame K | --time T] [--png FILE]
                                           [--size W H] [--color speed|vz|ke]
                                           [--contacts force|branch] [--cut] [--frame-range]

Grains are true-size spheres coloured by speed, contacts tubes coloured by normal force and
thickened with it (--contacts branch: coloured by the model's branch of Fig. 2), walls
translucent; --cut removes the near half (y below the middle): a section through a bed.
Colour ranges are those of the whole run (as in an animation) unless --frame-range. Default: the last frame, written to OUTDIR/render.png.
"""
import argparse
import os
import sys

sys.dont_write_bytecode = True  # keep the source tree free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import dem_pipeline as dp  # noqa: E402
from paraview import simple as pv  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("outdir", help="the case's --out folder (holding vtk/)")
    which = ap.add_mutually_exclusive_group()
    which.add_argument("--frame", type=int, help="frame index, negative from the end (default -1)")
    which.add_argument("--time", type=float, help="time in s; the nearest frame is shown")
    ap.add_argument("--png", help="output image (default OUTDIR/render.png)")
    ap.add_argument("--size", type=int, nargs=2, default=[800, 600], metavar=("W", "H"))
    ap.add_argument("--color", choices=sorted(dp.GRAIN_COLOURS), default="speed",
                    help="grain colouring (default speed)")
    ap.add_argument("--contacts", choices=["force", "branch"], default="force",
                    help="contact colouring: normal force or the model's branch (default force)")
    ap.add_argument("--cut", action="store_true", help="remove the near half: a section through a bed")
    ap.add_argument("--frame-range", action="store_true",
                    help="colour ranges of the shown frame only (default: of the whole run)")
    a = ap.parse_args()

    _, st, view, scene = dp.setup(a.outdir, a.size, a.color,
                                  check=lambda st: dp.pick_frame(st, a.frame, a.time),
                                  contact_colour=a.contacts, cut=a.cut,
                                  range_frame=(lambda st: dp.pick_frame(st, a.frame, a.time)) if a.frame_range else None)
    k = dp.pick_frame(st, a.frame, a.time)
    t = st["times"][k]
    dp.show_time(view, scene, t)
    png = a.png or os.path.join(a.outdir, "render.png")
    pv.SaveScreenshot(png, view, ImageResolution=list(a.size))
    print("frame %d/%d  t = %.6g s  %d contact(s)  -> %s"
          % (k, len(st["times"]) - 1, t, st["ncontacts"][k], png))


if __name__ == "__main__":
    main()

"""Load a saved state (e.g. paraview/column.pvsm) headless and render it to a PNG.

    xvfb-run -a pvbatch paraview/render_state.py STATE --png FILE [--data-dir DIR]
                                                 [--frame K] [--size W H]

Without --data-dir the file names stored in the state are used as they are (relative ones
against the current directory). With --data-dir, ParaView looks for files of the same
names under DIR instead ("Search files under specified directory" in the GUI), so the
state works on output written anywhere, e.g. --data-dir /tmp/col/vtk.
"""
import argparse
import os
import sys
import xml.etree.ElementTree as ET

from paraview import simple as pv


def state_files(state):
    """The FileName values of the readers saved in a .pvsm."""
    root = ET.parse(state).getroot()
    return [e.get("value") for p in root.iter("Proxy") if p.get("group") == "sources"
            for prop in p.iter("Property") if prop.get("name") == "FileName"
            for e in prop.iter("Element")]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("state")
    ap.add_argument("--png", required=True)
    ap.add_argument("--data-dir", help="search the state's data files under this directory")
    ap.add_argument("--frame", type=int, help="time-step index (default: the state's time)")
    ap.add_argument("--size", type=int, nargs=2, default=[800, 600], metavar=("W", "H"))
    a = ap.parse_args()
    if not os.path.isfile(a.state):
        sys.stderr.write("error: %s does not exist\n" % a.state)
        sys.exit(1)
    if a.data_dir and not os.path.isdir(a.data_dir):
        sys.stderr.write("error: %s does not exist\n" % a.data_dir)
        sys.exit(1)

    if not a.data_dir:
        # Check before loading: a missing file makes LoadState print pages of VTK errors.
        for fn in state_files(a.state):
            if not os.path.isfile(fn):
                sys.stderr.write("error: %s (named in %s) not found; run from the repository "
                                 "root or pass --data-dir\n" % (fn, a.state))
                sys.exit(1)
        pv.LoadState(a.state)
    else:
        # restrict: fail loudly rather than silently keep a stale path from the state
        pv.LoadState(a.state, data_directory=a.data_dir, restrict_to_data_directory=True)
    view = pv.GetActiveView() or pv.GetRenderViews()[0]
    scene = pv.GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    if a.frame is not None:
        times = list(scene.TimeKeeper.TimestepValues)
        if not -len(times) <= a.frame < len(times):
            sys.stderr.write("error: frame %d out of range (%d frames)\n" % (a.frame, len(times)))
            sys.exit(1)
        scene.AnimationTime = times[a.frame]
    view.ViewSize = list(a.size)
    pv.Render(view)
    pv.SaveScreenshot(a.png, view, ImageResolution=list(a.size))
    print("state %s, t = %.6g s -> %s" % (a.state, view.ViewTime, a.png))


if __name__ == "__main__":
    main()

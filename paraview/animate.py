"""Render every (or every N-th) frame of a DEM run to PNGs, and a movie where possible.

    xvfb-run -a pvbatch paraview/animate.py OUTDIR [--every N] [--size W H]
                                            [--color speed|vz|ke] [--movie avi|ogv|none]

Same look as render.py. PNGs go to OUTDIR/frames/frame_0000.png, frame_0001.png, ...
(numbered consecutively, whatever N is); the movie to OUTDIR/frames/animation.<ext>.
A movie writer that is missing or fails is reported and the PNGs are kept.
"""
import argparse
import glob
import os
import sys
import tempfile

sys.dont_write_bytecode = True  # keep the source tree free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import dem_pipeline as dp  # noqa: E402
from paraview import simple as pv  # noqa: E402


def save_movie(path, view, scene, size, every, fps):
    """SaveAnimation picks the writer from the extension (avi: FFMPEG, ogv: Theora). It
    may raise, return False or leave no file depending on the build: check the file."""
    if os.path.exists(path):
        os.remove(path)
    # FFMPEG prints one "deprecated pixel format" line per frame on fd 2: catch fd 2 in a
    # file and pass on everything else.
    sys.stderr.flush()
    saved, log = os.dup(2), tempfile.TemporaryFile(mode="w+")
    os.dup2(log.fileno(), 2)
    try:
        ok = pv.SaveAnimation(path, view, scene, ImageResolution=list(size),
                              FrameRate=fps, FrameStride=every)
    except Exception as e:  # a writer missing from this ParaView build
        ok, err = False, e
    else:
        err = None
    finally:
        sys.stderr.flush()
        os.dup2(saved, 2)
        os.close(saved)
        log.seek(0)
        sys.stderr.write("".join(l for l in log if "deprecated pixel format" not in l))
        log.close()
    if err is not None:
        print("movie: %s not written (%s)" % (path, err))
        return False
    if ok is False or not os.path.isfile(path) or os.path.getsize(path) == 0:
        print("movie: %s not written (no writer for this format in this ParaView)" % path)
        return False
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("outdir", help="the case's --out folder (holding vtk/)")
    ap.add_argument("--every", type=int, default=1, help="keep every N-th frame (default 1)")
    ap.add_argument("--size", type=int, nargs=2, default=[800, 600], metavar=("W", "H"))
    ap.add_argument("--color", choices=sorted(dp.GRAIN_COLOURS), default="speed")
    ap.add_argument("--movie", choices=["avi", "ogv", "none"], default="avi",
                    help="movie format; the other one is tried if it fails (default avi)")
    ap.add_argument("--fps", type=int, default=10)
    a = ap.parse_args()
    if a.every < 1:
        dp.fail("--every must be >= 1")
    if a.size[0] % 2 or a.size[1] % 2:
        dp.fail("--size must be even in both directions (video encoders need it)")

    _, st, view, scene = dp.setup(a.outdir, a.size, a.color)
    frames = os.path.join(a.outdir, "frames")
    os.makedirs(frames, exist_ok=True)
    # A previous run (smaller --every, other movie format) would leave strays.
    for pattern in ("frame_*.png", "animation.*"):
        for old in glob.glob(os.path.join(frames, pattern)):
            os.remove(old)

    keep = list(range(0, len(st["times"]), a.every))
    for n, k in enumerate(keep):
        dp.show_time(view, scene, st["times"][k])
        pv.SaveScreenshot(os.path.join(frames, "frame_%04d.png" % n), view,
                          ImageResolution=list(a.size))
    print("%d PNG frames (every %d of %d) -> %s/frame_%%04d.png"
          % (len(keep), a.every, len(st["times"]), frames))

    if a.movie != "none":
        for ext in [a.movie] + [e for e in ("avi", "ogv") if e != a.movie]:
            path = os.path.join(frames, "animation." + ext)
            if save_movie(path, view, scene, a.size, a.every, a.fps):
                print("movie -> %s (%d bytes)" % (path, os.path.getsize(path)))
                break
        else:
            print("movie: none written; the PNG frames are kept")


if __name__ == "__main__":
    main()

#!/usr/bin/env bash
# The pvbatch scripts in paraview/ run headless on real column output: PNGs exist, are not
# blank, show contact tubes where there are contacts, change with time; the force-overlap
# CSV has a path with positive forces; the saved state loads and renders; bad input gives
# a one-line error. Usage: test_paraview.sh BIN_DIR
set -u
bin=${1:?usage: test_paraview.sh BIN_DIR}
src=$(cd "$(dirname "$0")/.." && pwd)
pvdir=$src/paraview
py=/usr/bin/python3  # Debian's python, which has numpy and matplotlib
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT

die() { echo "FAIL: $*"; exit 1; }
for tool in xvfb-run pvbatch "$py"; do
  command -v "$tool" > /dev/null || die "$tool not found (apt-get install paraview python3-paraview xvfb xauth python3-matplotlib)"
done
[ -x "$bin/column-pournin" ] || die "$bin/column-pournin not found"
# One X server for the whole test. A fresh `xvfb-run -a` per step was seen to make pvbatch
# abort in vtkXOpenGLRenderWindow::CreateAWindow now and then (display numbers reused
# while an earlier Xvfb shuts down, or taken by another job's Xvfb).
if [ -z "${TEST_PARAVIEW_XVFB:-}" ]; then
  export TEST_PARAVIEW_XVFB=1
  exec xvfb-run -a -s "-screen 0 1280x1024x24" bash "$0" "$@"
fi

# run NAME CMD...: run a step, log to $dir/NAME.log, stop on a non-zero exit.
run() {
  local name=$1; shift
  local t0=$SECONDS
  "$@" > "$dir/$name.log" 2>&1 || { echo "FAIL: $name exited $?: $*"; tail -n 20 "$dir/$name.log"; exit 1; }
  echo "ok   $name ($((SECONDS - t0)) s)"
}
# pvbatch on the X server started above. Under load (ctest -j2) XOpenDisplay was seen to
# fail now and then on a live Xvfb ("bad X server connection ... Aborting", SIGABRT before
# any rendering; or an abort inside vtkXOpenGLRenderWindow::CreateAWindow when several Xvfb
# servers start at once): retry those, and only those, with a growing pause (five tries a
# second apart all failed once, 20 December, with a mutation build beside ctest -j2).
# Also retried, twice at most: pvbatch killed by a signal or hung. Once (21 December, animate.py
# on the column, ctest -j2) it aborted inside ParaView ("corrupted double-linked list", SIGABRT)
# and its crash handler then waited on a lock for good, with no CPU used: ctest has no time
# limit there, so CI would have hung. A step takes under a minute; `timeout` ends it at 300 s
# (SIGKILL 10 s later: the hung handler ignores SIGTERM). A crash our scripts cause comes back
# every time and still fails; each retry is reported.
pvbatch_cmd=${TEST_PARAVIEW_PVBATCH:-pvbatch}  # a stand-in and a shorter limit, to test the retries
pvbatch_limit=${TEST_PARAVIEW_LIMIT:-300}
pvb() {
  local attempt rc crashes=0
  for attempt in 1 2 3 4 5 6 7 8; do
    timeout -k 10 "$pvbatch_limit" $pvbatch_cmd "$@" 2> "$dir/pvb.err"; rc=$?
    if [ "$rc" -ne 0 ] && grep -q -e "bad X server connection" -e "CreateAWindow" "$dir/pvb.err"; then
      echo "$*" >> "$dir/x-retries"
    elif { [ "$rc" -eq 124 ] || [ "$rc" -gt 128 ]; } && [ "$crashes" -lt 2 ]; then  # timed out, or a signal
      crashes=$((crashes + 1))
      echo "note: pvbatch $* ended with status $rc (timed out or killed by a signal), retried; it said:" >&2
      head -n 5 "$dir/pvb.err" >&2
      echo "crash $rc: $*" >> "$dir/x-retries"
    else
      cat "$dir/pvb.err" >&2
      return "$rc"
    fi
    sleep "$attempt"
  done
  # The X error itself, which the stack trace below it would push out of the log's tail.
  echo "pvbatch could not open its window $attempt times; first lines of the last error:" >&2
  head -n 5 "$dir/pvb.err" >&2
  return "$rc"
}
in_dir() { local d=$1; shift; (cd "$d" && "$@"); }

# expect_error NAME PATTERN CMD...: must exit non-zero with a one-line "error: ..." on stderr.
expect_error() {
  local name=$1 pattern=$2; shift 2
  "$@" > "$dir/$name.out" 2> "$dir/$name.err" && die "$name: exited 0, expected an error"
  grep -q "^error: .*$pattern" "$dir/$name.err" || { cat "$dir/$name.err"; die "$name: no 'error: ...$pattern' line"; }
  echo "ok   $name (refused: $(grep '^error:' "$dir/$name.err" | head -n 1))"
}

# (a) The column with gaps: contacts open and close. 167839 steps / 4000 = 42 frames.
run column-gap "$bin/column-pournin" --gap 5e-4 --vtk-every 4000 --out "$dir/col"
nframes=$(ls "$dir/col/vtk"/particles_*.vtu 2> /dev/null | wc -l)
[ "$nframes" -ge 20 ] || die "gap run wrote $nframes frames, expected at least 20"
# And the plain column with dense output, where contacts last long enough to follow.
run column-dense "$bin/column-pournin" --vtk-every 100 --out "$dir/dense"

# The first frame after 0 with a contact, from the plain-text vtu header.
early=
for ((k = 1; k < nframes; k++)); do
  if ! grep -q 'NumberOfCells="0"' "$(printf '%s/col/vtk/contacts_%06d.vtu' "$dir" "$k")"; then
    early=$k; break
  fi
done
[ -n "$early" ] || die "no frame of the gap run has a contact"

# (b) The scripts, headless.
run render-early pvb "$pvdir/render.py" "$dir/col" --frame "$early" --png "$dir/early.png"
run render-last pvb "$pvdir/render.py" "$dir/col" --png "$dir/last.png" --size 640 480
run render-first pvb "$pvdir/render.py" "$dir/col" --frame 0 --png "$dir/first.png"
run render-dense pvb "$pvdir/render.py" "$dir/dense" --time 3e-4 --png "$dir/dense.png"
# Contacts coloured by the model's branch, and the near half only (the view of a crater).
run render-branch pvb "$pvdir/render.py" "$dir/dense" --time 3e-4 --contacts branch --cut --png "$dir/branch.png"
grep -q " 0 contact(s)" "$dir/render-first.log" || die "render.py: frame 0 of the gap run should have no contact"
grep -q " [1-9][0-9]* contact(s)" "$dir/render-early.log" || die "render.py: frame $early should have a contact"
run animate pvb "$pvdir/animate.py" "$dir/col" --every 2 --size 400 300
run force-0-1 pvb "$pvdir/force_overlap.py" "$dir/dense" --i 0 --j 1 \
  --csv "$dir/c01.csv" --png "$dir/c01.png"
run force-0-w0 pvb "$pvdir/force_overlap.py" "$dir/dense" --i 0 --wall 0 \
  --csv "$dir/c0w0.csv" --png "$dir/c0w0.png"
# The state, once generated here with a relative data path and once as committed.
run make-state in_dir "$dir" pvb "$pvdir/make_state.py" col --state "$dir/col.pvsm"
grep -q '"col/vtk/particles.pvd"' "$dir/col.pvsm" || die "state does not hold the relative name col/vtk/particles.pvd"
run state-relative in_dir "$dir" pvb "$pvdir/render_state.py" col.pvsm --png "$dir/state.png"
run state-committed pvb "$pvdir/render_state.py" "$pvdir/column.pvsm" --data-dir "$dir/dense/vtk" \
  --frame 6 --png "$dir/state_committed.png"

# Bad input: one-line errors, non-zero exit.
expect_error render-missing "does not exist" pvb "$pvdir/render.py" "$dir/nothing"
expect_error render-frame "out of range" pvb "$pvdir/render.py" "$dir/col" --frame 999
expect_error force-absent "does not occur" pvb "$pvdir/force_overlap.py" "$dir/col" --i 3 --j 9

# (c) The images and the CSVs.
nanim=$(ls "$dir/col/frames"/frame_*.png 2> /dev/null | wc -l)
[ "$nanim" -eq $(((nframes + 1) / 2)) ] || die "animate wrote $nanim PNGs, expected $(((nframes + 1) / 2))"
if ls "$dir/col/frames"/animation.* > /dev/null 2>&1; then
  echo "ok   movie $(basename "$dir"/col/frames/animation.*) ($(stat -c %s "$dir"/col/frames/animation.*) bytes)"
else
  echo "note: no movie written (animate.py says why in $dir/animate.log); PNG frames checked"
fi

"$py" - "$dir" "$dir/col/frames"/frame_*.png <<'EOF' || exit 1
import csv, sys
import numpy as np
import matplotlib
matplotlib.use("Agg")
import matplotlib.image as mpimg

d, frames = sys.argv[1], sys.argv[2:]
bad = []

def img(path):
    try:
        a = mpimg.imread(path)
    except Exception as e:
        bad.append("%s: unreadable (%s)" % (path, e))
        return None
    a = a[..., :3].astype(float)
    if a.max() > 1.0:
        a /= 255.0
    # Not blank: not one colour, and the scene (not only text) covers part of the image.
    nonwhite = np.mean(np.any(a < 0.9, axis=2))
    if a.std() < 0.03 or nonwhite < 0.03:
        bad.append("%s looks blank (std %.4f, non-white %.3f)" % (path, a.std(), nonwhite))
    return a

def tube_pixels(a):
    """Share of warm pixels (red to yellow: the upper half of the force colour map) in the
    middle of the image, away from the scalar bars. Grains are blue to white and the wall
    blue-grey, so only a contact tube (even seen through a grain) is warm there."""
    h, w, _ = a.shape
    c = a[:, int(0.3 * w):int(0.7 * w)]
    return np.mean(c[..., 0] > c[..., 2] + 0.15)

ims = {n: img("%s/%s.png" % (d, n)) for n in
       ("early", "last", "first", "dense", "branch", "c01", "c0w0", "state", "state_committed")}
for f in frames:
    img(f)
if ims["early"] is not None and ims["last"] is not None:
    e, l = ims["early"], ims["last"]
    def small(a):  # the two differ in size (--size is tested too): compare on 160x120
        h, w, _ = a.shape
        h, w = h - h % 120, w - w % 160
        return a[:h, :w].reshape(120, h // 120, 160, w // 160, 3).mean(axis=(1, 3))
    diff = np.abs(small(e) - small(l)).mean()
    print("early/last mean abs difference %.4f" % diff)
    if diff < 0.002:
        bad.append("early and last renders do not differ (mean abs difference %.5f)" % diff)
for n in ("dense", "state_committed"):
    if ims[n] is not None:
        share = tube_pixels(ims[n])
        print("%s: contact-tube pixels %.4f" % (n, share))
        if share < 0.001:
            bad.append("%s.png shows no contact tube (orange-red share %.5f)" % (n, share))
if ims["branch"] is not None and ims["dense"] is not None:
    diff = np.abs(ims["branch"] - ims["dense"]).mean()  # same size and frame: another colouring, half the grains
    print("branch/dense mean abs difference %.4f" % diff)
    if diff < 0.002:
        bad.append("the branch-coloured cut render equals the force-coloured one")
if ims["first"] is not None:
    share = tube_pixels(ims["first"])
    print("first (no contact): contact-tube pixels %.4f" % share)
    if share > 0.0003:
        bad.append("first.png has no contact but shows tube colours (%.5f)" % share)

for name in ("c01", "c0w0"):
    path = "%s/%s.csv" % (d, name)
    with open(path) as f:
        rows = list(csv.DictReader(f))
    forces = [float(r["force_N"]) for r in rows]
    overlaps = [float(r["overlap_m"]) for r in rows]
    positive = sum(x > 0 for x in forces)
    print("%s: %d rows, %d with force > 0, max %.1f N, max overlap %.3g m"
          % (name, len(rows), positive, max(forces, default=0), max(overlaps, default=0)))
    if positive < 10:
        bad.append("%s has %d rows with a positive force, expected at least 10" % (path, positive))
    if "branch" not in rows[0]:
        bad.append("%s has no branch column (pournin has branches)" % path)

if bad:
    print("\n".join("FAIL: " + b for b in bad))
    sys.exit(1)
print("ok   %d images and 2 CSVs checked" % (len(ims) + len(frames)))
EOF
[ -f "$dir/x-retries" ] && echo "note: $(wc -l < "$dir/x-retries") pvbatch run(s) repeated after an X connection failure or a crash" && grep "^crash" "$dir/x-retries"
echo "all paraview checks passed"

#!/usr/bin/python3
"""cases/impact_size.py's bookkeeping, run end to end on stand-in binaries.

The study's runs take hours, so what is checked here is what the script itself decides: every
impact gets its own run folder (8 mm - 1 nm prints as 8 mm at six digits, so the nudged runs
need a tag of their own), the nudged aims are the spot's minus k nm in x, the nudged runs stay
out of the spots' table, and the report's spread is the sample standard deviation of the depths
the binaries gave. The stand-in impact writes a final depth that is a known function of its aim
and drop height. Exit status 1 and one line per failure."""
import json
import math
import os
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "..", "cases", "impact_size.py")
failures = []


def check(what, ok):
    if not ok:
        failures.append(what)


# The stand-in binaries: each records its command line in its --out and writes a summary.
DEPOSITION = r'''#!/usr/bin/python3
import json, os, sys
out = sys.argv[sys.argv.index("--out") + 1]
json.dump({"surface": 0.0207}, open(os.path.join(out, "summary.json"), "w"))
json.dump(sys.argv, open(os.path.join(out, "argv.json"), "w"))
'''
IMPACT = r'''#!/usr/bin/python3
import json, os, sys
a = sys.argv
val = lambda k, d: float(a[a.index(k) + 1]) if k in a else d
out = a[a.index("--out") + 1]
h, x = val("--drop-height", 0), val("--aim-x", 0)
n = round((round(x, 3) - x) / 1e-9)  # the nudge: 0, 1, 2 nm below the spot
d = 1e-3 * (4 + 10 * h + 100 * x + 0.5 * n)  # mm: the spot 0.1 per mm, each nudge 0.5
json.dump({"grains": 6000, "impact_speed": 1.0, "final_depth": d, "total_drop": h + d, "stopping_time": 0.02,
           "dissipated": 0.9, "impact_energy": 0.5, "potential_lost": 0.5, "max_overlap_over_radius": 0.01,
           "wall_seconds": 1.0}, open(os.path.join(out, "summary.json"), "w"))
json.dump(a, open(os.path.join(out, "argv.json"), "w"))
'''

with tempfile.TemporaryDirectory() as tmp:
    bin_dir = os.path.join(tmp, "bin")
    os.makedirs(bin_dir)
    for name, text in (("deposition-viscoelastic", DEPOSITION), ("impact-viscoelastic", IMPACT)):
        with open(os.path.join(bin_dir, name), "w") as f:
            f.write(text)
        os.chmod(os.path.join(bin_dir, name), 0o755)
    out = os.path.join(tmp, "out")
    cmd = [sys.executable, SCRIPT, "--bin", bin_dir, "--out", out, "--replicates", "1", "--other-t-c", "--no-deep",
           "--spots", "4,4", "8,8", "--nudges", "2", "--heights", "0.01", "0.2", "--jobs", "2"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    check(f"impact_size.py exit status {p.returncode}: {p.stderr.strip()[-300:]}", p.returncode == 0)
    runs = os.path.join(out, "runs")
    impacts = sorted(d for d in os.listdir(runs) if d.startswith("impact_")) if os.path.isdir(runs) else []
    # 3 spots (middle, (4, 4), corner) and 2 nudges of the middle and of the corner, at 2 heights.
    check(f"{len(impacts)} impact folders, expected 14: {impacts}", len(impacts) == 14)
    aims = {}
    for d in impacts:
        argv = json.load(open(os.path.join(runs, d, "argv.json")))
        check(f"{d}: ran into its own folder", argv[argv.index("--out") + 1] == os.path.join(runs, d))
        aims[d] = (float(argv[argv.index("--aim-x") + 1]) if "--aim-x" in argv else 0.0,
                   float(argv[argv.index("--aim-y") + 1]) if "--aim-y" in argv else 0.0)
    for k in (1, 2):
        for spot, (x, y) in (("", (0.0, 0.0)), ("_at8,8", (0.008, 0.008))):
            d = f"impact_shallow_x1_h0.01{spot or '_at0,0'}_nudge{k}nm"
            check(f"{d}: aim {aims.get(d)}, expected ({x} - {k} nm, {y})",
                  d in aims and math.isclose(aims[d][0], x - k * 1e-9, rel_tol=0, abs_tol=1e-15) and aims[d][1] == y)
    report = open(os.path.join(out, "report.md")).read() if os.path.isfile(os.path.join(out, "report.md")) else ""
    m = re.search(r"hit at (\d+) spots", report)
    check(f"the spots' table counts {m.group(1) if m else 'no'} spots, expected 3 (nudges left out)",
          m is not None and m.group(1) == "3")
    # The corner at h = 0.2 m: depths 4 + 2 + 0.8 = 6.8, then 7.3 and 7.8 mm: mean 7.3, sd 0.5.
    row = re.search(r"\| shallow x1 at \(8, 8\) mm \| 0\.2 \| 3 \| 6\.80, 7\.30, 7\.80 \| 7\.30 \| 0\.50 \| 0\.068 \|", report)
    check("the corner's nudge row at h = 0.2 m is missing or wrong:\n" +
          "\n".join(ln for ln in report.splitlines() if "nudged" in ln or "| 0.2 | 3 |" in ln), row is not None)
    check("the middle's nudge rows are missing", report.count("| shallow x1 | 0.01 | 3 |") == 1)
    # Bad input: one line naming the option and what it allows, exit status not 0, nothing run.
    fresh = os.path.join(tmp, "fresh")
    for bad, line in ((["--nudges", "-1"], "error: --nudges = -1: allowed 0, 1, 2, ..."),
                      (["--spots", "4,x"], "error: --spots = 4,x: each x,y in mm, within 8 mm of the middle"),
                      (["--spots", "9,0"], "error: --spots = 9,0: each x,y in mm, within 8 mm of the middle"),
                      (["--spots", "nan,0"], "error: --spots = nan,0: each x,y in mm, within 8 mm of the middle")):
        p = subprocess.run(cmd + bad + ["--out", fresh], capture_output=True, text=True)
        check(f"{' '.join(bad)}: exit status {p.returncode}, stderr {p.stderr.strip()!r}, expected {line!r}",
              p.returncode != 0 and p.stderr.strip() == line)
        check(f"{' '.join(bad)}: ran something into {fresh}", not os.path.exists(fresh))

for line in failures:
    print(line)
print(f"{len(failures)} failures")
sys.exit(1 if failures else 0)

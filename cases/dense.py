#!/usr/bin/python3
"""Dense scenes with the four force models: a deposition per model, and projectile impacts on
a settled bed over a sweep of drop heights.

    /usr/bin/python3 cases/dense.py --bin build/bin --out results/dense

1. deposition-<model>: N grains (polydisperse, periodic sides) rained onto a floor with each
   model; does the bed come to rest (kinetic energy below 1e-5 N m g d), when, at which
   packing fraction and coordination. Kinetic energy against time in one PNG.
2. A bed for the impacts, deposited once (viscoelastic, so that every model starts from the
   same grains), then impact-<model> for every model and drop height: penetration against
   time, and final depth d against the total drop H = h + d (the projectile's whole fall).
3. A rest test: a small bed per model with a criterion a thousand times stricter.
Writes CSV + PNG and OUT/report.md (a section of the reproduction's report). cases/reproduce.py
runs this too.
"""
import argparse
import concurrent.futures as cf
import csv
import json
import math
import os
import subprocess
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MODELS = ["viscoelastic", "walton", "pournin", "pournin_gross"]
COLOR = {"viscoelastic": "tab:blue", "walton": "tab:orange", "pournin": "tab:green", "pournin_gross": "tab:red"}
LABEL = {"viscoelastic": "viscoelastic", "walton": "Walton-Braun", "pournin": "paper's model, printed",
         "pournin_gross": "paper's model, gross"}
HEIGHTS = [0.01, 0.05, 0.2]  # drop heights (m): impact speeds 0.44, 0.99, 1.98 m/s
# The impacts' contact duration. The deepest overlap under the projectile grows as v t_c: at the
# deposition's 0.1 ms it reached 15 % of a radius at 1 m/s, and at 2 m/s the run stopped at the
# simulator's 20 % (grains going through each other). A quarter of it keeps the deepest below 10 %
# at 2 m/s (the report's "deepest overlap / R" column says what each run reached). The impact bed
# is deposited with it too: a bed settled at 0.1 ms and then made 16 times stiffer is not at rest
# (its overlaps push it apart), and in a 2 ms relax its contacts gave up 2 - 5 % of the energy a
# 1 cm drop brings, on top of it (dissipated / brought 1.02 - 1.05; a 5 or 10 ms relax: 1.007, 1.063).
IMPACT_T_C = 2.5e-5


REUSE = False  # --reuse: keep the runs already in OUT/runs


# Options that say where and how a run reports, not what it computes (results do not depend
# on the thread count).
NOT_PHYSICS = ("--out", "--quiet", "--overwrite", "--threads")


def options(command):
    """A command line's options as {name: value}: numbers as numbers (2.5e-5 is 2.5e-05), files
    by their real path (seen from the folder the script runs in)."""
    opts, k = {}, 0
    while k < len(command):
        name = command[k]
        k += 1
        if not name.startswith("--"):
            continue
        value = True
        if k < len(command) and not command[k].startswith("--"):
            value, k = command[k], k + 1
            try:
                value = float(value)
            except ValueError:
                if os.path.exists(value):  # an input file, however it was named from here
                    value = os.path.realpath(value)
        if name not in NOT_PHYSICS:
            opts[name] = value
    return opts


def same_run(binary, command, out):
    """Whether `out` holds a finished run of this computation: its provenance names the same
    binary and the same options (where it wrote and how it reported aside). A summary left by
    other options, another model or an unfinished run is not reused."""
    try:
        with open(os.path.join(out, "provenance.json")) as f:
            prov = json.load(f)
        first = prov["sessions"][0]["command_line"]
    except (OSError, ValueError, KeyError, IndexError, TypeError):
        return False
    return (prov.get("status") == "complete" and os.path.basename(first[0]) == os.path.basename(binary) and
            options(first[1:]) == options(command))


def run(binary, args, out):
    """Run one case binary into `out`; its summary, or None and its error line."""
    done = os.path.join(out, "summary.json")
    command = args + ["--quiet", "--out", out, "--overwrite"]
    if REUSE and os.path.isfile(done) and same_run(binary, command, out):
        with open(done) as f:
            return json.load(f), ""
    os.makedirs(out, exist_ok=True)
    p = subprocess.run([binary] + command, capture_output=True, text=True)
    if p.returncode != 0:
        last = p.stderr.strip().splitlines()[-1] if p.stderr.strip() else f"exit status {p.returncode}"
        return None, last.removeprefix("error: ")
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f), ""


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def plot_ke(runs, prefix, results, threshold, label, title, png):
    """Kinetic energy / (N m g d) against time, one curve per model that ran."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for m in MODELS:
        s, _ = results[m]
        if s is None:
            continue
        ke = read_csv(os.path.join(runs, f"{prefix}_{m}", "kinetic_energy.csv"))
        scale = s["kinetic_energy"] / s["kinetic_energy_over_N_m_g_d"]
        ax.semilogy([float(r["time"]) for r in ke], [float(r["kinetic_energy"]) / scale for r in ke],
                    color=COLOR[m], label=LABEL[m])
    ax.axhline(threshold, color="k", ls=":", lw=1, label=label)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("kinetic energy / (N m g d)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--out", default="results/dense")
    ap.add_argument("--grains", type=int, default=2000, help="grains of the per-model deposition")
    ap.add_argument("--width", type=float, default=0.012, help="deposition: periodic side (m); 12 d: ~12 d deep")
    ap.add_argument("--max-time", type=float, default=0.6, help="deposition: give up settling after (s)")
    ap.add_argument("--bed-grains", type=int, default=6000, help="grains of the impact bed")
    ap.add_argument("--bed-width", type=float, default=0.016, help="impact bed: periodic side (m)")
    ap.add_argument("--diameter", type=float, default=0.004, help="projectile diameter (m), steel")
    ap.add_argument("--heights", type=float, nargs="+", default=HEIGHTS)
    ap.add_argument("--impact-t-c", type=float, default=IMPACT_T_C,
                    help="contact duration of the impact bed's deposition and of the impacts (s)")
    ap.add_argument("--rest-grains", type=int, default=500, help="the rest test's bed")
    ap.add_argument("--rest-ke", type=float, default=1e-9, help="the rest test's criterion, of N m g d")
    ap.add_argument("--rest-time", type=float, default=0.5, help="the rest test's longest run (s)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--vtk", action="store_true", help="ParaView frames of one impact per reading")
    ap.add_argument("--reuse", action="store_true", help="keep the runs already done in OUT/runs by the same command (their summary)")
    a = ap.parse_args(argv)
    global REUSE
    REUSE = a.reuse
    t0 = time.time()
    out, runs = a.out, os.path.join(a.out, "runs")
    os.makedirs(runs, exist_ok=True)
    for case in ("deposition", "impact"):
        for m in MODELS:
            if not os.access(os.path.join(a.bin, f"{case}-{m}"), os.X_OK):
                sys.exit(f"error: {a.bin}/{case}-{m} not found; build first (see README)")
    exe = lambda case, m: os.path.join(a.bin, f"{case}-{m}")  # noqa: E731
    # One OpenMP thread per run, runs side by side: the scenes here are small.
    os.environ["OMP_NUM_THREADS"] = "1"
    report = []

    # 1. Deposition per model, and the impact bed.
    dep, jobs = {}, {}
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        bed_dir = os.path.join(runs, "bed")
        jobs["bed"] = pool.submit(run, exe("deposition", "viscoelastic"),
                                  ["--grains", str(a.bed_grains), "--width", str(a.bed_width), "--max-time", "1",
                                   "--t-c", str(a.impact_t_c)], bed_dir)
        for m in MODELS:
            jobs[m] = pool.submit(run, exe("deposition", m), ["--grains", str(a.grains), "--width", str(a.width),
                                                            "--max-time", str(a.max_time)],
                                  os.path.join(runs, f"deposition_{m}"))
        for k, j in jobs.items():
            dep[k] = j.result()
    bed, err = dep.pop("bed")
    if bed is None:
        sys.exit(f"error: the impact bed did not deposit: {err}")

    rows = []
    for m in MODELS:
        s, err = dep[m]
        if s is None:
            rows.append([m, "error", err])
            continue
        rows.append([m, s["settled"], s["settling_time"], s["end_time"], s["kinetic_energy_over_N_m_g_d"],
                     s["packing_fraction"], s["coordination_bulk"], s["max_overlap_over_radius"], s["wall_seconds"]])
    plot_ke(runs, "deposition", dep, 1e-5, "settled below",
            f"deposition of {a.grains} grains, e_n = 0.9, mu = 0.5, alpha = 0.5", os.path.join(out, "deposition_ke.png"))
    write_csv(os.path.join(out, "deposition.csv"),
              ["model", "settled", "settling_time", "end_time", "ke_over_Nmgd", "packing_fraction",
               "coordination_bulk", "max_overlap_over_radius", "wall_seconds"], rows)

    report += ["## Dense scenes: deposition with each model", "",
               f"`deposition-<model> --grains {a.grains} --width {a.width} --max-time {a.max_time}` (radii 0.45 .. "
               f"0.55 mm, periodic sides {a.width / 1e-3:g} d, e_n = e_t = 0.9, t_c = 0.1 ms, mu = 0.5, alpha = 0.5, dt = t_c/50); settled when the "
               "kinetic energy falls below 1e-5 N m g d. Packing fraction and coordination in the bulk (4 d from "
               "floor and surface).", "", "![deposition](deposition_ke.png)", "",
               "| model | comes to rest | at t (s) | KE / (N m g d) at the end | packing fraction | coordination | "
               "largest overlap / R | wall time (s) |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r[1] == "error":
            report.append(f"| {r[0]} | error: {r[2]} | | | | | | |")
            continue
        at = f"{r[2]:.3f}" if r[1] else f"no (stopped at {r[3]:.2f})"
        report.append(f"| {LABEL[r[0]]} | {'yes' if r[1] else 'no'} | {at} | {r[4]:.2g} | {r[5]:.3f} | {r[6]:.2f} | "
                      f"{r[7]:.2g} | {r[8]:.0f} |")
    report.append("")

    # 2. Impacts on the bed, every model and height.
    bed_file = os.path.join(bed_dir, "bed.data")
    imp = {}
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        jobs = {}
        for m in MODELS:
            for h in a.heights:
                args = ["--bed", bed_file, "--diameter", str(a.diameter), "--drop-height", str(h), "--max-time", "0.1",
                        "--t-c", str(a.impact_t_c)]
                if a.vtk and h == a.heights[len(a.heights) // 2] and m in ("pournin", "pournin_gross", "viscoelastic"):
                    args += ["--vtk-every", "500"]
                jobs[(m, h)] = pool.submit(run, exe("impact", m), args, os.path.join(runs, f"impact_{m}_h{h:g}"))
        for k, j in jobs.items():
            imp[k] = j.result()

    rows = []
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    mid = a.heights[len(a.heights) // 2]
    for m in MODELS:
        pts = []
        for h in a.heights:
            s, err = imp[(m, h)]
            if s is None:
                rows.append([m, h, "error", err])
                continue
            rows.append([m, h, s["impact_speed"], s["final_depth"], s["max_depth"], s["total_drop"],
                         s["stopping_time"], s["dissipated"] / (s["impact_energy"] + s["potential_lost"]),
                         s["energy_balance_error"], s["max_overlap_over_radius"], s["wall_seconds"]])
            pts.append((s["total_drop"], s["final_depth"]))
            if h == mid:
                pen = read_csv(os.path.join(runs, f"impact_{m}_h{h:g}", "penetration.csv"))
                ax2.plot([1e3 * float(r["time"]) for r in pen], [1e3 * float(r["depth"]) for r in pen],
                         color=COLOR[m], label=LABEL[m])
        if pts:
            ax1.loglog([p[0] for p in pts], [1e3 * p[1] for p in pts], "o-", color=COLOR[m], label=LABEL[m])
    ok = [r for r in rows if r[2] != "error"]
    if ok:  # a H^(1/3) line through the middle of the data, for the eye (Uehara et al. 2003)
        H0 = math.exp(sum(math.log(r[5]) for r in ok) / len(ok))
        d0 = math.exp(sum(math.log(max(r[3], 1e-9)) for r in ok) / len(ok))
        Hs = [min(r[5] for r in ok), max(r[5] for r in ok)]
        ax1.loglog(Hs, [1e3 * d0 * (H / H0) ** (1 / 3) for H in Hs], "k:", lw=1, label="d ~ H^(1/3)")
    ax1.set_xlabel("total drop H = h + d (m)")
    ax1.set_ylabel("final depth d (mm)")
    ax1.set_title(f"{1e3 * a.diameter:g} mm steel sphere on a {bed['grains']}-grain bed")
    ax1.legend(fontsize=8)
    ax2.set_xlabel("time after impact (ms)")
    ax2.set_ylabel("depth of the projectile's bottom below the surface (mm)")
    ax2.set_title(f"penetration, drop height {mid:g} m")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "impact_depth.png"), dpi=120)
    plt.close(fig)
    write_csv(os.path.join(out, "impact.csv"),
              ["model", "drop_height", "impact_speed", "final_depth", "max_depth", "total_drop", "stopping_time",
               "dissipated_over_energy_brought", "energy_balance_error", "max_overlap_over_radius", "wall_seconds"], rows)

    report += ["## Dense scenes: a projectile falling on a bed", "",
               f"A bed of {bed['grains']} grains deposited once (`deposition-viscoelastic --grains {a.bed_grains} "
               f"--width {a.bed_width} --t-c {a.impact_t_c:g}`: packing fraction {bed['packing_fraction']:.3f}, surface at "
               f"{1e3 * bed['surface']:.1f} mm), then `impact-<model> --diameter {a.diameter} --drop-height h "
               f"--t-c {a.impact_t_c:g}` for every model (steel, 7800 kg/m^3; the bed first relaxes 2 ms under the "
               "model; the depositions' contact parameters but for t_c, shorter so that the deepest overlap stays a "
               "few per cent of a radius at 2 m/s; energy ledger on). Depth: the projectile's bottom below the bed surface; the run "
               "stops 5 ms after the projectile has slowed below 1 % of its impact speed for good. Dissipated: the "
               "contacts' exact work lost, over the energy brought (kinetic energy at impact plus the potential "
               "energy lost after it, projectile and bed). Deepest overlap: of any two grains, over the smaller "
               "radius, every 10 steps.", "",
               "![impact](impact_depth.png)", "",
               "| model | h (m) | v (m/s) | final depth (mm) | deepest (mm) | H = h + d (m) | stopping time (ms) | "
               "dissipated / brought | energy balance error | deepest overlap / R | wall time (s) |",
               "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r[2] == "error":
            report.append(f"| {LABEL[r[0]]} | {r[1]:g} | error: {r[3]} | | | | | | | | |")
            continue
        st = f"{1e3 * r[6]:.1f}" if r[6] is not None else "not stopped"
        report.append(f"| {LABEL[r[0]]} | {r[1]:g} | {r[2]:.2f} | {1e3 * r[3]:.2f} | {1e3 * r[4]:.2f} | {r[5]:.4f} | "
                      f"{st} | {r[7]:.3f} | {r[8]:.1e} | {r[9]:.3f} | {r[10]:.0f} |")
    report.append("")

    # 3. Does a bed come to rest? The criterion above (1e-5 N m g d) is met by every model: in a
    # bed, Coulomb friction does most of the dissipating. A thousand times stricter, on a smaller
    # bed, tells a bed that keeps cycling (the printed model's resting contacts, Fig. 6) from
    # one that stops.
    rest = {}
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        jobs = {m: pool.submit(run, exe("deposition", m),
                               ["--grains", str(a.rest_grains), "--width", "0.008", "--settle-ke", str(a.rest_ke),
                                "--max-time", str(a.rest_time)], os.path.join(runs, f"rest_{m}")) for m in MODELS}
        for m, j in jobs.items():
            rest[m] = j.result()
    rows = []
    for m in MODELS:
        s, err = rest[m]
        if s is None:
            rows.append([m, "error", err])
            continue
        rows.append([m, s["settled"], s["settling_time"], s["end_time"], s["kinetic_energy_over_N_m_g_d"],
                     s["wall_seconds"]])
    plot_ke(runs, "rest", rest, a.rest_ke, "at rest below", f"{a.rest_grains} grains: do they come to rest?",
            os.path.join(out, "rest_ke.png"))
    write_csv(os.path.join(out, "rest.csv"), ["model", "at_rest", "time", "end_time", "ke_over_Nmgd", "wall_seconds"], rows)
    report += ["## Dense scenes: does the bed come to rest?", "",
               f"Every model meets the settling criterion above; a stricter one tells more: `deposition-<model> "
               f"--grains {a.rest_grains} --width 0.008 --settle-ke {a.rest_ke:g} --max-time {a.rest_time:g}` "
               "(same contact parameters).", "", "![rest](rest_ke.png)", "",
               "| model | kinetic energy below the criterion | at t (s) | KE / (N m g d) at the end | wall time (s) |",
               "|---|---|---|---|---|"]
    for r in rows:
        if r[1] == "error":
            report.append(f"| {LABEL[r[0]]} | error: {r[2]} | | | |")
            continue
        report.append(f"| {LABEL[r[0]]} | {'yes' if r[1] else 'no'} | "
                      f"{f'{r[2]:.3f}' if r[1] else f'not by {r[3]:.2f}'} | {r[4]:.2g} | {r[5]:.0f} |")
    report.append("")
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("\n".join(report))
    print(f"wrote {out}/report.md, deposition_ke.png, impact_depth.png, rest_ke.png ({2 * len(MODELS) + 1 + len(imp)} runs, "
          f"{time.time() - t0:.0f} s)")
    return report


if __name__ == "__main__":
    main()

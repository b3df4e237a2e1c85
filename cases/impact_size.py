#!/usr/bin/python3
"""Does the impact's depth law depend on the size of the bed? The reproduction's impact bed
(cases/dense.py: 6000 grains, periodic sides 16 mm, 20.7 mm deep) gives a final depth growing as
H^0.25 - 0.26 with the total drop H, where experiments on wide, deep beds give H^(1/3) (Uehara et
al., PRL 90, 194301, 2003). A 4 mm projectile meets its own periodic images 16 mm away and stops
3 diameters above the floor; experiments find that side walls about a diameter away reduce the
depth (Seguin, Bertho, Gondret 2008, arXiv:0805.4189) and a near bottom deepens it at low drop
heights (Nelson et al., PRL 101, 068001, 2008). This script runs one model's impacts at the
same drop heights on

  - the reproduction's bed (6000 grains, 16 mm sides, 20.7 mm deep);
  - the same bed tiled 2 x 2, 3 x 3 and 4 x 4 sideways (impact --replicate: 32, 48 and 64 mm
    sides, the same grains and depth, so only the distance to the periodic images changes; the
    odd tilings are hit on the single bed's middle, the even ones on its corner);
  - a bed twice as deep (12000 grains, 16 mm sides), deposited the same way;
  - the reproduction's bed deposited and hit at other contact durations (--other-t-c);
  - the reproduction's bed hit at other spots (--spots, impact --aim-x/--aim-y; the corner
    (8, 8) mm is the spot the middles of the 2 x 2 and 4 x 4 tilings hit), for the scatter a
    spot brings;
  - the reproduction's bed hit at its middle and its corner with the aim moved by 1, 2, ...
    --nudges nm: a millionth of a grain's diameter, so what these runs scatter is the impact's
    chaos alone (docs/dense/size/nudges: 1.7 - 2.3 % of a depth);

and fits the exponent of final depth against H on each. Not part of the reproduction (about 80
minutes on two cores, 10 more for the spots, 15 more for three nudges and about an hour more for
the 4 x 4 tiling, whose three impacts took 32 - 38 minutes of one core each; docs/dense/size
has its last report, docs/dense/size/nudges that of five nudges).

    /usr/bin/python3 cases/impact_size.py --bin build/bin --out results/impact_size
"""
import argparse
import concurrent.futures as cf
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import dense  # noqa: E402  (its run(), write_csv() and matplotlib set-up)

plt = dense.plt
SIDE = 0.016  # the reproduction's bed: periodic sides (m), as cases/dense.py deposits it
HALF = 0.5 * SIDE  # its corner is (HALF, HALF) from the middle, the spot the even tilings' middles hit
NUDGE = 1e-9  # m: the aim's nudge (1e-6 of a grain's diameter), far below any spot's effect


def fit_exponent(pts):
    """Least-squares slope of log d against log H."""
    xs = [math.log(H) for H, _ in pts]
    ys = [math.log(d) for _, d in pts]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)


def spread(vs):
    """Mean, sample standard deviation, smallest and largest."""
    m = sum(vs) / len(vs)
    sd = math.sqrt(sum((v - m) ** 2 for v in vs) / (len(vs) - 1)) if len(vs) > 1 else float("nan")
    return m, sd, min(vs), max(vs)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--out", default="results/impact_size")
    ap.add_argument("--model", default="viscoelastic", choices=dense.MODELS)
    ap.add_argument("--heights", type=float, nargs="+", default=dense.HEIGHTS)
    ap.add_argument("--diameter", type=float, default=0.004)
    ap.add_argument("--t-c", type=float, default=dense.IMPACT_T_C)
    ap.add_argument("--replicates", type=int, nargs="+", default=[1, 2, 3, 4], help="n x n tilings of the shallow bed")
    ap.add_argument("--other-t-c", type=float, nargs="*", default=[1e-4, 1.25e-5],
                    help="the shallow bed and its impacts at these contact durations too")
    ap.add_argument("--spots", nargs="*", default=["4,4", "-4,4", "4,-4", "-4,-4", "8,8"],
                    help="aims x,y (mm from the middle) on the reproduction's bed, besides the middle")
    ap.add_argument("--nudges", type=int, default=3,
                    help="the middle and the corner of the reproduction's bed hit again with the aim moved by "
                         "1, 2, ... NUDGES nm in x: the scatter of chaos alone (0: none)")
    ap.add_argument("--deep", action=argparse.BooleanOptionalAction, default=True, help="the bed twice as deep")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--reuse", action="store_true", help="keep the runs already done in OUT/runs by the same command (their summary)")
    a = ap.parse_args(argv)
    dense.REUSE = a.reuse
    try:
        spots = [tuple(1e-3 * float(v) for v in sp.split(",")) for sp in a.spots]
    except ValueError:
        spots = [()]
    if any(len(sp) != 2 or not max(abs(v) for v in sp) <= HALF for sp in spots):
        sys.exit(f"error: --spots = {' '.join(a.spots)}: each x,y in mm, within {1e3 * HALF:g} mm of the middle")
    if a.nudges < 0:
        sys.exit(f"error: --nudges = {a.nudges}: allowed 0, 1, 2, ...")
    a.heights = sorted(a.heights)  # the fit over "the lowest two" takes the first two
    t0 = time.time()
    runs = os.path.join(a.out, "runs")
    os.makedirs(runs, exist_ok=True)
    exe = lambda case: os.path.join(a.bin, f"{case}-{a.model}")  # noqa: E731
    for case in ("deposition", "impact"):
        if not os.access(exe(case), os.X_OK):
            sys.exit(f"error: {exe(case)} not found; build first (see README)")
    os.environ["OMP_NUM_THREADS"] = "1"

    # Beds: the reproduction's, one twice as deep, and the reproduction's at other contact
    # durations (each deposited at the t_c of its impacts: a bed made stiffer after settling is
    # not at rest). All with the viscoelastic model, as cases/dense.py does.
    tc = a.t_c
    beds = {"shallow": (6000, tc)} | ({"deep": (12000, tc)} if a.deep else {})
    beds.update({f"shallow_tc{t:g}": (6000, t) for t in a.other_t_c})
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        jobs = {k: pool.submit(dense.run, os.path.join(a.bin, "deposition-viscoelastic"),
                               ["--grains", str(n), "--width", repr(SIDE), "--max-time", "1", "--t-c", str(t)],
                               os.path.join(runs, f"bed_{k}")) for k, (n, t) in beds.items()}
        bed = {k: j.result() for k, j in jobs.items()}
    for k, (s, err) in bed.items():
        if s is None:
            sys.exit(f"error: the {k} bed did not deposit: {err}")

    # (label, bed, n x n tiling, t_c, aim in m from the middle)
    cases = [(f"shallow x{n}", "shallow", n, tc, (0, 0)) for n in a.replicates]
    cases += [("deep x1", "deep", 1, tc, (0, 0))] if a.deep else []
    cases += [(f"shallow x1, t_c {t:g} s", f"shallow_tc{t:g}", 1, t, (0, 0)) for t in a.other_t_c]
    cases += [(f"shallow x1 at ({1e3 * x:g}, {1e3 * y:g}) mm", "shallow", 1, tc, (x, y)) for x, y in spots]
    # The nudged runs: the same spot, the aim moved by k nm towards -x (a nudge the spot's own
    # effect would turn into 1e-7 of a depth), so that what they scatter is the impact's chaos,
    # which amplifies any difference, a rounding included. Their base is the spot's own run.
    nudged = {}  # base label -> [nudged labels]
    nudge_tag = {}  # nudged label -> its run folder's tag: 8 mm - 1 nm prints as 8 mm at six digits
    for base, aim in (("shallow x1", (0, 0)), (f"shallow x1 at ({1e3 * HALF:g}, {1e3 * HALF:g}) mm", (HALF, HALF))):
        for k in range(1, a.nudges + 1):
            label = f"{base}, nudged {k} nm"
            nudged.setdefault(base, []).append(label)
            nudge_tag[label] = f"_at{1e3 * aim[0]:g},{1e3 * aim[1]:g}_nudge{k}nm"
            cases.append((label, "shallow", 1, tc, (aim[0] - k * NUDGE, aim[1])))
        if a.nudges and base not in [c[0] for c in cases]:  # the base spot, when the options left it out
            cases.append((base, "shallow", 1, tc, aim))
    aim_tag = lambda label, aim: nudge_tag.get(label, "" if aim == (0, 0) else f"_at{1e3 * aim[0]:g},{1e3 * aim[1]:g}")  # noqa: E731
    imp = {}
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        jobs = {}
        # The costliest first, so that the workers finish together.
        for label, b, n, t, aim in sorted(cases, key=lambda c: -beds[c[1]][0] * c[2] ** 2 / c[3]):
            for h in a.heights:
                args = ["--bed", os.path.join(runs, f"bed_{b}", "bed.data"), "--replicate", str(n), "--diameter",
                        str(a.diameter), "--drop-height", str(h), "--max-time", "0.1", "--t-c", str(t)]
                if aim != (0, 0):
                    args += ["--aim-x", repr(aim[0]), "--aim-y", repr(aim[1])]
                jobs[(label, h)] = pool.submit(dense.run, exe("impact"), args,
                                               os.path.join(runs, f"impact_{b}_x{n}_h{h:g}{aim_tag(label, aim)}"))
        for k, j in jobs.items():
            imp[k] = j.result()

    COLUMNS = ["bed", "grains", "side", "surface", "t_c", "aim_x", "aim_y", "drop_height", "impact_speed", "final_depth", "total_drop",
               "stopping_time", "dissipated_over_energy_brought", "max_overlap_over_radius", "wall_seconds"]
    rows, fits = [], {}  # a dict per impact, keyed by COLUMNS, or {bed, drop_height, error}
    fig, ax = plt.subplots(figsize=(7, 4.8))
    for label, b, n, t, aim in cases:
        s_bed = bed[b][0]
        pts = []
        for h in a.heights:
            s, err = imp[(label, h)]
            if s is None:
                rows.append(dict(bed=label, drop_height=h, error=err))
                continue
            rows.append(dict(bed=label, grains=s["grains"], side=SIDE * n, surface=s_bed["surface"], t_c=t,
                             aim_x=aim[0], aim_y=aim[1], drop_height=h, impact_speed=s["impact_speed"], final_depth=s["final_depth"],
                             total_drop=s["total_drop"], stopping_time=s["stopping_time"],
                             dissipated_over_energy_brought=s["dissipated"] / (s["impact_energy"] + s["potential_lost"]),
                             max_overlap_over_radius=s["max_overlap_over_radius"], wall_seconds=s["wall_seconds"]))
            pts.append((s["total_drop"], s["final_depth"]))
        # Over every height, and over the lowest two alone (a run at t_c = 0.1 ms stops at 20 cm:
        # the deepest overlap passes the simulator's bound), so that every bed has a comparable figure.
        low_ran = all(imp[(label, h)][0] is not None for h in a.heights[:2])
        fits[label] = (fit_exponent(pts) if len(pts) == len(a.heights) else None,
                       fit_exponent(pts[:2]) if low_ran else None)
        if len(pts) >= 2 and aim == (0, 0) and label not in nudge_tag:  # the spots: their spread, in the table below
            ax.loglog([p[0] for p in pts], [1e3 * p[1] for p in pts], "o-",
                      label=f"{label}: {SIDE * n * 1e3:g} mm sides, {1e3 * s_bed['surface']:.1f} mm deep, "
                            f"t_c {t:g} s" + (f": H^{fits[label][0]:.3f}" if fits[label][0] else ""))
    ok = [r for r in rows if "error" not in r]
    if ok:
        Hs = [min(r["total_drop"] for r in ok), max(r["total_drop"] for r in ok)]
        d0 = min(r["final_depth"] for r in ok)
        ax.loglog(Hs, [1e3 * d0 * (H / Hs[0]) ** (1 / 3) for H in Hs], "k:", lw=1, label="H^(1/3)")
    ax.set_xlabel("total drop H = h + d (m)")
    ax.set_ylabel("final depth d (mm)")
    ax.set_title(f"{1e3 * a.diameter:g} mm steel sphere, {dense.LABEL[a.model]} model: the bed's size")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "impact_size.png"), dpi=120)
    plt.close(fig)
    dense.write_csv(os.path.join(a.out, "impact_size.csv"), COLUMNS,
                    [[r["bed"], r["drop_height"], "error", r["error"]] if "error" in r else [r[c] for c in COLUMNS]
                     for r in rows])
    nudge_range = "1" if a.nudges == 1 else f"1 - {a.nudges}"
    rep = ["## The impact's depth law and the bed's size", "",
           f"`cases/impact_size.py`: `impact-{a.model} --diameter {a.diameter} --t-c {a.t_c:g}` at drop heights "
           f"{', '.join(f'{h:g}' for h in a.heights)} m on the reproduction's bed (`deposition-viscoelastic --grains "
           f"6000 --width {SIDE:g} --t-c {a.t_c:g}`), that bed tiled n x n sideways (`--replicate n`, n = "
           f"{', '.join(map(str, a.replicates))})" + (", a bed twice as deep (12000 grains)" if a.deep else "") +
           "; the reproduction's bed also hit off its middle (`--aim-x`, `--aim-y`)" +
           (f", and at its middle and corner with the aim nudged by {nudge_range} nm" if a.nudges else "") +
           ". Exponent: least squares of log d against log H.", "",
           "![size](impact_size.png)", "",
           "| bed | grains | side (mm) | depth of the bed (mm) | t_c (s) | h (m) | final depth (mm) | H (m) | "
           "stopping time (ms) | dissipated / brought | deepest overlap / R | wall time (s) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            rep.append(f"| {r['bed']} | | | | | {r['drop_height']:g} | error: {r['error']} | | | | | |")
            continue
        st = f"{1e3 * r['stopping_time']:.1f}" if r["stopping_time"] is not None else "not stopped"
        rep.append(f"| {r['bed']} | {r['grains']} | {1e3 * r['side']:g} | {1e3 * r['surface']:.1f} | {r['t_c']:g} | "
                   f"{r['drop_height']:g} | {1e3 * r['final_depth']:.2f} | {r['total_drop']:.4f} | {st} | "
                   f"{r['dissipated_over_energy_brought']:.3f} | {r['max_overlap_over_radius']:.3f} | "
                   f"{r['wall_seconds']:.0f} |")
    fmt = lambda v: "" if v is None else f"{v:.3f}"  # noqa: E731
    lo = " - ".join(f"{h:g}" for h in a.heights[:2])
    rep += ["", f"| bed | exponent of d against H, every height | over h = {lo} m |", "|---|---|---|"]
    rep += [f"| {k} | {fmt(v[0])} | {fmt(v[1])} |" for k, v in fits.items()]
    # The spots of the reproduction's bed side by side: how much a depth and the exponent owe to
    # where the projectile lands (sample standard deviation over the spots that ran).
    spot = [c[0] for c in cases if c[1] == "shallow" and c[2] == 1 and c[0] not in nudge_tag]  # the middle first
    if len(spot) > 1:
        rep += ["", f"The reproduction's bed ({1e3 * SIDE:g} mm sides) hit at {len(spot)} spots ("
                f"{', '.join(k.split(' at ')[1] if ' at ' in k else '(0, 0) mm' for k in spot)} from the middle):", "",
                "| h (m) | spots | mean final depth (mm) | standard deviation (mm) | smallest - largest (mm) | sd / mean |",
                "|---|---|---|---|---|---|"]
        for h in a.heights:
            ds = [1e3 * imp[(k, h)][0]["final_depth"] for k in spot if imp[(k, h)][0] is not None]
            if len(ds) > 1:
                m, sd, lo_, hi_ = spread(ds)
                rep.append(f"| {h:g} | {len(ds)} | {m:.2f} | {sd:.2f} | {lo_:.2f} - {hi_:.2f} | {sd / m:.3f} |")
        ex = [fits[k][0] for k in spot if fits[k][0] is not None]
        if len(ex) > 1:
            m, sd, lo_, hi_ = spread(ex)
            rep += ["", f"Exponent over every height, {len(ex)} spots: mean {m:.3f}, standard deviation {sd:.3f}, "
                    f"{lo_:.3f} - {hi_:.3f}."]
    # The same grains under the projectile at every width: the middle of an n x n tiling is the
    # single bed's middle for odd n, its corner (8, 8) mm for even n (the box's middle is n x 8 mm
    # from its edge), so each spot of the single bed has a series of widths.
    series = {}
    for label, b, n, t, aim in cases:
        if b != "shallow" or t != tc or label in nudge_tag:
            continue
        if n == 1:
            spot_mm = (round(1e3 * aim[0], 6), round(1e3 * aim[1], 6))
        elif aim == (0, 0):
            spot_mm = (0.0, 0.0) if n % 2 else (1e3 * HALF, 1e3 * HALF)
        else:
            continue
        series.setdefault(spot_mm, []).append((n, label))
    series = {k: sorted(v) for k, v in series.items() if len(v) > 1}
    if series:
        rep += ["", "The same spot of the same grains, the bed widened (the middle of an n x n tiling is the single "
                "bed's middle for odd n, its corner (8, 8) mm for even n):", "",
                "| spot (mm) | side (mm) | " + " | ".join(f"d at h = {h:g} m (mm)" for h in a.heights) +
                " | exponent, every height |", "|---|---|" + "---|" * len(a.heights) + "---|"]
        for spot_mm, members in series.items():
            for n, label in members:
                ds = [f"{1e3 * imp[(label, h)][0]['final_depth']:.2f}" if imp[(label, h)][0] is not None else "failed"
                      for h in a.heights]
                rep.append(f"| ({spot_mm[0]:g}, {spot_mm[1]:g}) | {1e3 * SIDE * n:g} | " + " | ".join(ds) + f" | {fmt(fits[label][0])} |")
    # The nudged runs beside their base: the scatter of chaos alone, against which the spots'
    # scatter and the widths' moves are to be read.
    if nudged:
        rep += ["", f"The same spot hit again with the aim moved by {nudge_range} nm in -x (1e-6 of a grain's diameter: "
                "what these scatter is the impact's chaos, not the spot; sample standard deviation over the base run "
                "and its nudges):", "",
                "| spot | h (m) | runs | final depths (mm): base, nudged | mean (mm) | standard deviation (mm) | sd / mean |",
                "|---|---|---|---|---|---|---|"]
        for base, labs in nudged.items():
            for h in a.heights:
                ds = [1e3 * imp[(k, h)][0]["final_depth"] for k in [base] + labs if imp[(k, h)][0] is not None]
                if len(ds) > 1:
                    m, sd, _, _ = spread(ds)
                    rep.append(f"| {base} | {h:g} | {len(ds)} | {', '.join(f'{d:.2f}' for d in ds)} | {m:.2f} | "
                               f"{sd:.2f} | {sd / m:.3f} |")
            ex = [fits[k][0] for k in [base] + labs if fits[k][0] is not None]
            if len(ex) > 1:
                m, sd, _, _ = spread(ex)
                rep += [f"| {base} | exponent | {len(ex)} | {', '.join(f'{e:.3f}' for e in ex)} | {m:.3f} | {sd:.3f} | |"]
    rep.append("")
    with open(os.path.join(a.out, "report.md"), "w") as f:
        f.write("\n".join(rep))
    print("\n".join(f"{k}: d ~ H^{fmt(v[0])} (every height), H^{fmt(v[1])} (lowest two)" for k, v in fits.items()))
    print(f"wrote {a.out}/report.md, impact_size.png, impact_size.csv ({len(imp)} impacts, {time.time() - t0:.0f} s)")


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""Reproduce the paper's numerical experiments (Figs. 4-8) with the four force models.

    /usr/bin/python3 cases/reproduce.py --bin build/bin --out results

Runs the case binaries (column-<model>, bead_on_plane-<model>, and through cases/dense.py
deposition-<model> and impact-<model>), keeps every run's output
under OUT/runs/, writes one CSV and one PNG per figure into OUT/, and a report OUT/report.md
that lists every figure with its numbers and states, for each claim of the paper, whether
these runs reproduce it. Nothing here is tuned: the binaries run the equations as written.
The paper's model runs in two readings of "the energy brought" (docs/pournin_gross.md):
as printed (pournin, each unloading aims at e_n^2 E) and gross (pournin_gross, at e_n^2 W - R);
beyond the figures, a map over (e_n, alpha) of the column and Fig. 6's t_e against alpha.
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

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import dense  # noqa: E402  (the dense scenes; their CSV helpers serve here too)
from dense import read_csv, write_csv  # noqa: E402

MODELS = ["viscoelastic", "walton", "pournin", "pournin_gross"]
READINGS = ["pournin", "pournin_gross"]  # the paper's model, as printed and gross
LABEL = {"viscoelastic": "viscoelastic (Eqs. 10-11)", "walton": "Walton-Braun (Eqs. 12-15)",
         "pournin": "paper's model, printed (e^2 E)", "pournin_gross": "paper's model, gross (e^2 W - R)"}
COLOR = {"viscoelastic": "tab:blue", "walton": "tab:orange", "pournin": "tab:green", "pournin_gross": "tab:red"}
# Map over (e_n, alpha) at l_i = 0, alpha as a fraction of its bound e_n^2; Fig. 6's t_e scan.
MAP_EN = [0.3, 0.5, 0.7, 0.8, 0.9, 0.95]
MAP_FRAC = [0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
TE_EN, TE_STEPS = [0.9, 0.95], 20
V0, TC, EN, ALPHA = -0.2, 1e-4, 0.9, 0.5  # the paper's column defaults


def run(binary, args, out):
    """Run one case binary into folder `out`; return its summary and stderr."""
    os.makedirs(out, exist_ok=True)
    p = subprocess.run([binary] + args + ["--out", out, "--overwrite"], capture_output=True, text=True)
    if p.returncode != 0:
        return None, p.stderr.strip()
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f), p.stderr.strip()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="build/bin", help="folder with the case binaries")
    ap.add_argument("--out", default="results", help="output folder")
    ap.add_argument("--points", type=int, default=31, help="Fig. 4: gap ratios from 1e-3 to 1e2")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--no-dense", action="store_true",
                    help="skip the dense scenes (cases/dense.py: deposition per model, impact sweep, rest test; 34 min on 2 loaded cores)")
    a = ap.parse_args()
    t0 = time.time()
    out, runs = a.out, os.path.join(a.out, "runs")
    os.makedirs(runs, exist_ok=True)
    exe = {(case, m): os.path.join(a.bin, f"{case}-{m}") for case in ("column", "bead_on_plane") for m in MODELS}
    for e in exe.values():
        if not os.access(e, os.X_OK):
            sys.exit(f"error: {e} not found; build first (see README)")

    jobs = {}
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        # Fig. 4: epsilon against l_i/(|v_i| t_c), log-spaced, plus l_i = 0.
        ratios = [10 ** (-3 + 5 * k / (a.points - 1)) for k in range(a.points)]
        for m in MODELS:
            for k, r in enumerate([0.0] + ratios):
                gap = r * abs(V0) * TC
                jobs[("fig4", m, k)] = pool.submit(run, exe[("column", m)], ["--gap", repr(gap)],
                                                   os.path.join(runs, f"fig4_{m}_{k:02d}"))
        # Figs. 5, 7, 8: the two gaps of the paper, with the paths of contacts 1, 4, 7, 10.
        for m in MODELS:
            for gap in (0.0, 5e-4):
                jobs[("col", m, gap)] = pool.submit(run, exe[("column", m)], ["--gap", repr(gap), "--record", "1,4,7,10"],
                                                    os.path.join(runs, f"column_{m}_gap{gap:g}"))
        # Fig. 6: the bead on a plane. alpha = 0.5 and 0.9 at e_n = 0.95 (both within
        # alpha <= e_n^2), the other two models alongside, and alpha = 0.9 at e_n = 0.9.
        bead = {("pournin", 0.5): ["--e-n", "0.95", "--alpha", "0.5"],
                ("pournin", 0.9): ["--e-n", "0.95", "--alpha", "0.9"],
                ("pournin_gross", 0.5): ["--e-n", "0.95", "--alpha", "0.5"],
                ("pournin_gross", 0.9): ["--e-n", "0.95", "--alpha", "0.9"],
                ("viscoelastic", None): ["--e-n", "0.95"], ("walton", None): ["--e-n", "0.95"],
                ("pournin-refused", 0.9): ["--e-n", "0.9", "--alpha", "0.9"]}
        for (m, al), args in bead.items():
            jobs[("bead", m, al)] = pool.submit(run, exe[("bead_on_plane", m.split("-")[0])],
                                                args + ["--duration", "0.02", "--sample-every", "4"],
                                                os.path.join(runs, f"bead_{m}_{al}"))
        # Fig. 6 redone: t_e against alpha over (0, e_n^2], both readings, 500 t_c.
        for en in TE_EN:
            for k in range(1, TE_STEPS + 1):
                al = en * en if k == TE_STEPS else en * en * k / TE_STEPS  # the bound itself, to the bit
                for m in READINGS:
                    jobs[("te", m, en, k)] = pool.submit(run, exe[("bead_on_plane", m)],
                                                         ["--e-n", repr(en), "--alpha", repr(al), "--sample-every", "1000"],
                                                         os.path.join(runs, f"te_{m}_{en}_{k:02d}"))
        # The map over (e_n, alpha) at l_i = 0; Walton does not depend on alpha.
        for en in MAP_EN:
            jobs[("map", "walton", en, None)] = pool.submit(run, exe[("column", "walton")], ["--e-n", repr(en)],
                                                            os.path.join(runs, f"map_walton_{en}"))
            for f in MAP_FRAC:
                for m in READINGS:
                    jobs[("map", m, en, f)] = pool.submit(run, exe[("column", m)], ["--e-n", repr(en), "--alpha", repr(f * en * en)],
                                                          os.path.join(runs, f"map_{m}_{en}_{f}"))
        res = {k: v.result() for k, v in jobs.items()}
    for k, (s, err) in res.items():
        if s is None and k != ("bead", "pournin-refused", 0.9):
            sys.exit(f"error: run {k} failed: {err}")

    report = ["# Reproduction of Pournin, Liebling & Mocellin, Phys. Rev. E 65, 011302 (2001)", "",
              "Generated by `cases/reproduce.py` from the runs under `runs/` (every run keeps its "
              "`summary.json`). Column defaults (Sec. IV.A): 10 beads of 0.188 kg, radius 0.018 m, "
              f"v_i = {V0} m/s, e_n = {EN}, t_c = {TC} s, alpha = {ALPHA}, dt = t_c/200. Models are "
              "calibrated by Eqs. (22), (24), (28) with each contact's own m_eff.", ""]

    # ---------------------------------------------------------------- Fig. 4
    rows, eps = [], {m: [] for m in MODELS}
    for k, r in enumerate([0.0] + ratios):
        row = [r]
        for m in MODELS:
            s = res[("fig4", m, k)][0]
            row.append(s["epsilon"])
            eps[m].append(s["epsilon"])
        rows.append(row)
    write_csv(os.path.join(out, "fig4_epsilon.csv"), ["gap_ratio"] + MODELS, rows)
    fig, ax = plt.subplots(figsize=(6, 4))
    for m in MODELS:
        ax.semilogx(ratios, eps[m][1:], "o-", ms=3, color=COLOR[m], label=LABEL[m])
    ax.set_xlabel(r"$l_i / (|v_i|\, t_c)$")
    ax.set_ylabel(r"$\epsilon = E_{kin,f} / E_{kin,i}$")
    ax.set_title("Fig. 4: kinetic energy kept by the column")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fig4_epsilon.png"), dpi=130)
    plt.close(fig)
    diss0 = {m: 1 - eps[m][0] for m in MODELS}
    report += ["## Fig. 4: epsilon against l_i/(|v_i| t_c)", "", "![Fig. 4](fig4_epsilon.png)", "",
               f"{len(ratios)} gap ratios log-spaced over 1e-3 .. 1e2, plus l_i = 0 (`fig4_epsilon.csv`). "
               "In Sec. IV.B the paper's \"Delta t\" is the contact duration t_c, not the time step: "
               "epsilon depends on l_i/(|v_i| t_c) only (tested in `tests/test_column.cpp`).", "",
               "| gap ratio | " + " | ".join(MODELS) + " |", "|---|" + "---|" * len(MODELS)]
    for k in [0, 1, len(ratios) // 2, len(ratios)]:
        report.append(f"| {rows[k][0]:.3g} | " + " | ".join(f"{v:.4f}" for v in rows[k][1:]) + " |")
    report.append("")

    # ---------------------------------------------------------------- Fig. 5
    fig, axes = plt.subplots(len(MODELS), 4, figsize=(12, 2.7 * len(MODELS)))
    paths = {}
    for i, m in enumerate(MODELS):
        pts = read_csv(os.path.join(runs, f"column_{m}_gap0", "force_overlap.csv"))
        for j, c in enumerate([1, 4, 7, 10]):
            sel = [p for p in pts if int(p["contact"]) == c]
            paths[(m, c)] = len(sel)
            ax = axes[i][j]
            ax.plot([1e6 * float(p["overlap"]) for p in sel], [float(p["force"]) for p in sel], color=COLOR[m], lw=0.8)
            ax.set_title(f"{m}, contact {c}", fontsize=9)
            if i == len(MODELS) - 1:
                ax.set_xlabel(r"overlap $\xi_n$ ($\mu$m)")
            if j == 0:
                ax.set_ylabel(r"force $\phi_n$ (N)")
    fig.suptitle(r"Fig. 5: force-overlap paths, $v_i$ = -0.2 m/s, $l_i$ = 0")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fig5_force_overlap.png"), dpi=110)
    plt.close(fig)
    for m in MODELS:
        os.replace(os.path.join(runs, f"column_{m}_gap0", "force_overlap.csv"), os.path.join(out, f"fig5_force_overlap_{m}.csv"))
    s0 = {m: res[("col", m, 0.0)][0] for m in MODELS}
    s5 = {m: res[("col", m, 5e-4)][0] for m in MODELS}
    report += ["## Fig. 5: force-overlap paths of contacts 1, 4, 7, 10 (l_i = 0)", "", "![Fig. 5](fig5_force_overlap.png)", "",
               "CSV: `fig5_force_overlap_<model>.csv` (contact, time, overlap, force). Load reversals per contact:", "",
               "| model | " + " | ".join(f"contact {c}" for c in (1, 4, 7, 10)) + " |", "|---|" + "---|" * 4]
    for m in MODELS:
        report.append(f"| {m} | " + " | ".join(str(s0[m]["contacts"][c - 1]["reversals"]) for c in (1, 4, 7, 10)) + " |")
    report += ["", "The first loading slope of contact 1 (bead on the plate, m_eff = m) is twice that of the "
               "bead-bead contacts (m_eff = m/2), as the paper notes.", ""]

    # ---------------------------------------------------------------- Figs. 7 and 8
    rows7, rows8 = [], []
    for gap, s in ((0.0, s0), (5e-4, s5)):
        for k in range(10):
            r7, r8 = [gap, k + 1], [gap, k + 1]
            for m in MODELS:
                c = s[m]["contacts"][k]
                r7 += [c["dissipated"] / c["work_in"], c["dissipated"] / c["net_at_last_unloading"]]
                r8.append(c["dissipated"])
            rows7.append(r7)
            rows8.append(r8)
    write_csv(os.path.join(out, "fig7_ratio.csv"), ["gap", "contact"] + [f"{m}_{d}" for m in MODELS for d in ("gross", "net_last")], rows7)
    write_csv(os.path.join(out, "fig8_dissipated.csv"), ["gap", "contact"] + MODELS, rows8)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, gap in zip(axes, (0.0, 5e-4)):
        sel = [r for r in rows7 if r[0] == gap]
        for i, m in enumerate(MODELS):
            ax.plot([r[1] for r in sel], [r[2 + 2 * i] for r in sel], "o-", color=COLOR[m], label=f"{m}: / gross work in")
            ax.plot([r[1] for r in sel], [r[3 + 2 * i] for r in sel], "s--", mfc="none", color=COLOR[m], label=f"{m}: / net work at last unloading")
        ax.axhline(1 - EN ** 2, color="k", lw=0.7, ls=":")
        ax.set_title(f"l_i = {gap:g} m")
        ax.set_xlabel("contact index (1 = plate)")
    axes[0].set_ylabel("dissipated / energy brought")
    axes[0].legend(fontsize=7)
    fig.suptitle("Fig. 7: energy dissipated over energy brought, per contact (dotted: 1 - e_n^2)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fig7_ratio.png"), dpi=120)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, gap in zip(axes, (0.0, 5e-4)):
        sel = [r for r in rows8 if r[0] == gap]
        for i, m in enumerate(MODELS):
            ax.plot([r[1] for r in sel], [1e3 * r[2 + i] for r in sel], "o-", color=COLOR[m], label=LABEL[m])
        ax.set_title(f"l_i = {gap:g} m")
        ax.set_xlabel("contact index (1 = plate)")
        ax.set_ylabel("dissipated (mJ)")
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 8: energy dissipated at each contact")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fig8_dissipated.png"), dpi=120)
    plt.close(fig)

    def ratio_stats(s, m, key):
        vals = [c["dissipated"] / c[key] for c in s[m]["contacts"]]
        return min(vals), max(vals)

    report += ["## Fig. 7: dissipated / brought, per contact", "", "![Fig. 7](fig7_ratio.png)", "",
               "Two readings of \"energy brought\" (`fig7_ratio.csv`): the gross work of all loading and "
               "reloading phases (the paper's words, Sec. VI), and the net work in - returned at the start of "
               "the contact's last unloading. For the paper's model, Eqs. (26)-(27) give back e_n^2 of the net "
               "work E at the start of each unloading, so at the end D = (1 - e_n^2) E(last unloading) exactly "
               "when the knee of Eq. (27) lies in [0, xi]; against the gross work the ratio is (1 - e_n^2)(1 - "
               "R_before/W) < 1 - e_n^2 as soon as an earlier unloading gave back R_before > 0 (README, "
               "\"Energy brought\").", "",
               "| model | gap | min..max gross | min..max net at last unloading | unloadings with the knee below 0 / beyond xi |", "|---|---|---|---|---|"]
    for gap, s in ((0.0, s0), (5e-4, s5)):
        for m in MODELS:
            g, n = ratio_stats(s, m, "work_in"), ratio_stats(s, m, "net_at_last_unloading")
            ch = sum(c["clamped_chord"] for c in s[m]["contacts"])
            dr = sum(c["clamped_drop"] for c in s[m]["contacts"])
            report.append(f"| {m} | {gap:g} | {g[0]:.4f} .. {g[1]:.4f} | {n[0]:.4f} .. {n[1]:.4f} | {ch} / {dr} |")
    report += ["", "## Fig. 8: energy dissipated at each contact", "", "![Fig. 8](fig8_dissipated.png)", "",
               "| model | total dissipated, l_i = 0 (mJ) | total, l_i = 5e-4 m (mJ) | energy balance error (0 / 5e-4) |", "|---|---|---|---|"]
    for m in MODELS:
        d0 = sum(c["dissipated"] for c in s0[m]["contacts"])
        d5 = sum(c["dissipated"] for c in s5[m]["contacts"])
        report.append(f"| {m} | {1e3 * d0:.3f} | {1e3 * d5:.3f} | {s0[m]['energy_balance_error']:.1e} / {s5[m]['energy_balance_error']:.1e} |")
    report.append("")

    # ---------------------------------------------------------------- Fig. 6
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    bead_rows = []
    for (m, al) in [("pournin", 0.5), ("pournin", 0.9), ("pournin_gross", 0.5), ("pournin_gross", 0.9),
                    ("viscoelastic", None), ("walton", None)]:
        folder = os.path.join(runs, f"bead_{m}_{al}")
        h = read_csv(os.path.join(folder, "overlap.csv"))
        lab = f"{m}, alpha = {al}" if al else m
        col = {("pournin", 0.9): "tab:olive", ("pournin_gross", 0.9): "tab:purple"}.get((m, al), COLOR[m])
        for ax, reading in zip(axes, READINGS):
            if m == reading or (m == "viscoelastic") or (m == "walton" and reading == "pournin"):
                ax.plot([1e3 * float(r["time"]) for r in h], [1e9 * float(r["overlap"]) for r in h], lw=0.7, color=col, label=lab)
        os.replace(os.path.join(folder, "overlap.csv"), os.path.join(out, f"fig6_overlap_{m}_{al}.csv"))
        s = res[("bead", m, al)][0]
        bead_rows.append((lab, s))
    for ax, reading, xmax in zip(axes, READINGS, (3, 8)):
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("overlap (nm)")
        ax.set_xlim(0, xmax)
        ax.set_title(f"{LABEL[reading]}")
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 6: bead (0.188 kg) released on a plane, e_n = 0.95")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fig6_overlap.png"), dpi=120)
    plt.close(fig)
    refused = res[("bead", "pournin-refused", 0.9)]
    report += ["## Fig. 6: bead on a plane", "", "![Fig. 6](fig6_overlap.png)", "",
               "alpha = 0.5 and 0.9 need e_n^2 >= 0.9, so e_n = 0.95 (CSV: `fig6_overlap_<model>_<alpha>.csv`). "
               "Settled means |force/weight - 1| < 1e-3 over the last 10% of 200 t_c.", "",
               "| run | settled | t_e (s) | force/weight range, last 10% | mean overlap, last 10% (nm) |", "|---|---|---|---|---|"]
    for lab, s in bead_rows:
        te = f"{s['t_e']:.3g}" if s["settled"] else "-"
        report.append(f"| {lab} | {'yes' if s['settled'] else 'no'} | {te} | {s['late_force_range_over_weight']:.3g} | {1e9 * s['late_mean_overlap']:.3f} |")
    report += ["", f"alpha = 0.9 at e_n = 0.9: the program says `{refused[1] if refused[0] is None else 'accepted (unexpected)'}` (exit status 2).", ""]

    # ---------------------------------------------------------------- Fig. 6 redone: t_e(alpha)
    te_rows, te = [], {}
    for en in TE_EN:
        for k in range(1, TE_STEPS + 1):
            al = en * en if k == TE_STEPS else en * en * k / TE_STEPS
            row = [en, al]
            for m in READINGS:
                s = res[("te", m, en, k)][0]
                te[(m, en, k)] = s["t_e"] if s["settled"] else None
                row += [s["t_e"] if s["settled"] else "", s["final_overlap"]]
            te_rows.append(row)
    write_csv(os.path.join(out, "fig6_t_e.csv"), ["e_n", "alpha"] + [f"{m}_{q}" for m in READINGS for q in ("t_e", "final_overlap")], te_rows)
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for en, ls in zip(TE_EN, ("o-", "s--")):
        pts = [(en * en * k / TE_STEPS, te[("pournin_gross", en, k)]) for k in range(1, TE_STEPS + 1) if te[("pournin_gross", en, k)]]
        ax.plot([p[0] for p in pts], [1e3 * p[1] for p in pts], ls, ms=4, color=COLOR["pournin_gross"], label=f"gross reading, e_n = {en}")
    ax.axvline(0.5, color="k", lw=0.6, ls=":")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\alpha$ (up to its bound $e_n^2$)")
    ax.set_ylabel(r"$t_e$ (ms)")
    ax.set_title("Fig. 6 redone: time to rest against alpha (printed reading: never)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fig6_t_e.png"), dpi=130)
    plt.close(fig)
    te_claim = []
    for en in TE_EN:
        vals = [(en * en * k / TE_STEPS, te[("pournin_gross", en, k)]) for k in range(1, TE_STEPS + 1)]
        ok = [v for v in vals if v[1] is not None]
        best = min(ok, key=lambda v: v[1]) if ok else None
        printed_settled = sum(1 for k in range(1, TE_STEPS + 1) if te[("pournin", en, k)] is not None)
        te_claim.append((en, len(ok), best, vals[-1], printed_settled))
    report += ["## Fig. 6 redone: t_e against alpha", "", "![t_e against alpha](fig6_t_e.png)", "",
               f"{TE_STEPS} values of alpha from e_n^2/{TE_STEPS} to e_n^2 per e_n, 500 t_c each, tolerance 1e-3 "
               "(`fig6_t_e.csv`, with the final overlaps). The gross reading comes to rest on 2b, at "
               "mg/(alpha k1): once the reloads are short every unloading drops to 2b, and each drop-and-reload from rest "
               "multiplies the distance to mg/k(2b) by (1 - 2 alpha) (docs/pournin_gross.md), fastest at alpha = 1/2 "
               "(dotted line).", "",
               "| e_n | gross: settled runs | smallest t_e (alpha) | t_e at alpha = e_n^2 | printed: settled runs |", "|---|---|---|---|---|"]
    for en, n_ok, best, last, n_printed in te_claim:
        bt = f"{1e3 * best[1]:.3f} ms ({best[0]:.3g})" if best else "-"
        lt = f"{1e3 * last[1]:.3f} ms" if last[1] else "not settled"
        report.append(f"| {en} | {n_ok} of {TE_STEPS} | {bt} | {lt} | {n_printed} of {TE_STEPS} |")
    report.append("")

    # ---------------------------------------------------------------- the (e_n, alpha) map
    map_rows, dev, eps_map = [], {}, {}
    for en in MAP_EN:
        target = 1 - en * en
        sw = res[("map", "walton", en, None)][0]
        wr = [c["dissipated"] / c["work_in"] for c in sw["contacts"]]
        dev[("walton", en)] = max(abs(r / target - 1) for r in wr)
        eps_map[("walton", en)] = sw["epsilon"]
        map_rows.append([en, "", "", "walton", sw["epsilon"], min(wr), max(wr), dev[("walton", en)], 0])
        for f in MAP_FRAC:
            for m in READINGS:
                sm = res[("map", m, en, f)][0]
                r = [c["dissipated"] / c["work_in"] for c in sm["contacts"]]
                dev[(m, en, f)] = max(abs(x / target - 1) for x in r)
                eps_map[(m, en, f)] = sm["epsilon"]
                clamped = sum(c["clamped_unloadings"] for c in sm["contacts"])
                map_rows.append([en, f * en * en, f, m, sm["epsilon"], min(r), max(r), dev[(m, en, f)], clamped])
    write_csv(os.path.join(out, "map_en_alpha.csv"),
              ["e_n", "alpha", "alpha_over_e2", "model", "epsilon", "ratio_min", "ratio_max", "max_rel_dev", "clamped_unloadings"], map_rows)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    cmap = plt.get_cmap("viridis")
    for i, en in enumerate(MAP_EN):
        col = cmap(i / (len(MAP_EN) - 1))
        for m, ls in (("pournin_gross", "o-"), ("pournin", "s--")):
            axes[0].plot(MAP_FRAC, [1 - eps_map[(m, en, f)] for f in MAP_FRAC], ls, ms=3, color=col, mfc="none" if m == "pournin" else col,
                         label=f"e_n = {en}" if m == "pournin_gross" else None)
            axes[1].semilogy(MAP_FRAC, [max(dev[(m, en, f)], 1e-16) for f in MAP_FRAC], ls, ms=3, color=col,
                             mfc="none" if m == "pournin" else col, label=f"e_n = {en}" if m == "pournin_gross" else None)
        for ax, v in ((axes[0], 1 - eps_map[("walton", en)]), (axes[1], dev[("walton", en)])):
            ax.axhline(v, color=col, lw=0.8, ls=":")
    axes[1].axhline(0.01, color="k", lw=1)
    axes[0].set_ylabel(r"energy dissipated by the column, $1 - \epsilon$")
    axes[1].set_ylabel(r"max over contacts of $|(E_d/W)/(1 - e_n^2) - 1|$")
    for ax in axes:
        ax.set_xlabel(r"$\alpha / e_n^2$")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7, title="solid: gross, dashed: printed, dotted: Walton", title_fontsize=7)
    fig.suptitle("The column at l_i = 0 over (e_n, alpha); the black line is 1 %")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "map_en_alpha.png"), dpi=120)
    plt.close(fig)
    within = {}
    for en in MAP_EN:
        ok = []
        for f in MAP_FRAC:
            if dev[("pournin_gross", en, f)] > 0.01:
                break
            ok.append(f)
        within[en] = ok[-1] if ok else None
    report += ["## The column at l_i = 0 over (e_n, alpha)", "", "![map](map_en_alpha.png)", "",
               f"e_n in {MAP_EN}, alpha/e_n^2 in {MAP_FRAC}; Walton's model has no alpha (`map_en_alpha.csv`: epsilon, "
               "the range of E_d/W over the 10 contacts, its largest relative deviation from 1 - e_n^2, and the "
               "clamped unloadings).", "",
               "| e_n | gross: 1 - epsilon at alpha/e_n^2 = 0.02 .. 1 | printed: 1 - epsilon | Walton: 1 - epsilon | gross: largest deviation of E_d/W | printed | Walton | gross within 1 % for alpha <= |",
               "|---|---|---|---|---|---|---|---|"]
    for en in MAP_EN:
        g = [1 - eps_map[("pournin_gross", en, f)] for f in MAP_FRAC]
        pr = [1 - eps_map[("pournin", en, f)] for f in MAP_FRAC]
        dg = [dev[("pournin_gross", en, f)] for f in MAP_FRAC]
        dp = [dev[("pournin", en, f)] for f in MAP_FRAC]
        w = within[en]
        report.append(f"| {en} | {g[0]:.3f} .. {g[-1]:.3f} | {pr[0]:.3f} .. {pr[-1]:.3f} | {1 - eps_map[('walton', en)]:.3f} | "
                      f"{min(dg):.1e} .. {max(dg):.2f} | {min(dp):.2f} .. {max(dp):.2f} | {dev[('walton', en)]:.2f} | "
                      + (f"{w * en * en:.3g} (alpha/e_n^2 = {w})" if w else "none tested") + " |")
    report += ["", "**Which alpha to use.** With the gross reading every contact of the dense column keeps E_d/W within "
               "1 % of 1 - e_n^2 for the alphas in the last column (up to the first grid value that breaks it). What breaks it "
               "are unloadings that must drop to 2b: their shortfall is bounded by (1 - e_n^2)^2 alpha^2 k1 x^2 / (2 (e_n^2 - "
               "alpha)) per reload (docs/pournin_gross.md), small for small alpha. The printed reading is off by tens of "
               "percent for every alpha; Walton's model has no such parameter.", ""]

    # ---------------------------------------------------------------- claims
    smallest = {m: 1 - eps[m][1] for m in MODELS}
    usual_10 = all(abs(diss0[m] - 0.1) < 0.03 for m in ("viscoelastic", "walton"))
    target = 1 - EN ** 2
    small = [k for k, r in enumerate([0.0] + ratios) if r <= 0.1]
    report += ["## The paper's claims against these runs", "",
               "Each claim is checked for both readings of the paper's model: *printed* (each unloading aims at e_n^2 E, "
               "E the net energy of Eq. 25) and *gross* (at e_n^2 W - R, W the work of all loading phases, R what was "
               "already given back; docs/pournin_gross.md).", "",
               f"1. *\"For dense media the usual models dissipate about ten percent of the initial energy\"* (Sec. IV.B). "
               f"At l_i = 0: viscoelastic {100 * diss0['viscoelastic']:.1f}%, Walton {100 * diss0['walton']:.1f}% "
               f"(at the smallest ratio {ratios[0]:.0e}: {100 * smallest['viscoelastic']:.1f}%, {100 * smallest['walton']:.1f}%). "
               + ("**Reproduced** for both." if usual_10 else
                  "**Reproduced for the viscoelastic model only.**" if abs(diss0["viscoelastic"] - 0.1) < 0.03 else "**Not reproduced.**")]
    # 2. more dissipation at small gaps
    line = "2. *\"The new model dissipates more than the others at small gaps\"* (Sec. VI, Figs. 4, 8). "
    for m in READINGS:
        more = all(diss0[m] > diss0[o] for o in ("viscoelastic", "walton"))
        n_more = sum(1 for k in small if all(eps[m][k] < eps[o][k] for o in ("viscoelastic", "walton")))
        line += (f"{'Printed' if m == 'pournin' else 'Gross'} reading: {100 * diss0[m]:.1f}% at l_i = 0, more than both classic models "
                 f"at {n_more} of the {len(small)} gap ratios <= 0.1: "
                 + ("**reproduced**. " if more and n_more == len(small) else
                    "**not reproduced** (more than the viscoelastic model, less than Walton's). " if diss0[m] > diss0["viscoelastic"] else "**not reproduced**. "))
    report.append(line)
    # 3. E_d/W = 1 - e_n^2 per contact
    line = (f"3. *\"E_d/E is always 1 - e_n^2 independently of the loading-unloading history\"* (Sec. VI, Fig. 7), E the gross "
            f"work of all loading phases. At l_i = 0, alpha = {ALPHA}: ")
    for m in READINGS:
        g0 = ratio_stats(s0, m, "work_in")
        n_ok = sum(1 for c in s0[m]["contacts"] if abs(c["dissipated"] / c["work_in"] - target) < 1e-6)
        cl = sum(c["clamped_unloadings"] for c in s0[m]["contacts"])
        line += (f"{'printed' if m == 'pournin' else 'gross'} reading {g0[0]:.4f} .. {g0[1]:.4f} against {target:.2f}, "
                 f"{n_ok} of 10 contacts within 1e-6, {cl} clamped unloadings; ")
    fg = min((f for f in MAP_FRAC if abs(f * EN * EN - 0.05) < 0.02), key=lambda f: abs(f * EN * EN - 0.05))
    line += (f"at alpha = {fg * EN * EN:.3g} the gross reading's largest deviation is {dev[('pournin_gross', EN, fg)]:.1e} "
             f"(printed {dev[('pournin', EN, fg)]:.2f}). Printed reading: **not reproduced** (it holds for the net energy at the "
             "last unloading when Eq. 27 is admissible, README item 8). Gross reading: an identity whenever the contact's "
             "last unloading is admissible, **reproduced for small alpha** (to round-off at alpha = "
             f"{fg * EN * EN:.3g}; within 1 % up to alpha = {within[EN] * EN * EN if within[EN] else 0:.3g} at e_n = {EN}), "
             f"**not at the paper's alpha = {ALPHA}**, where unloadings that must drop to 2b give back more than aimed.")
    report.append(line)
    # 4. the bead
    line = ("4. *\"The bead on a plane reaches equilibrium after t_e, the sooner the larger alpha, with a minimal t_e at the "
            "largest alpha\"* (Sec. V, Fig. 6). Printed reading: the bead never settles (" + ", ".join(
                f"{c[4]} of {TE_STEPS} alphas at e_n = {c[0]}" for c in te_claim)
            + " settled): after a rebound on 2b it reloads at k(1) and Eq. (27) puts the next knee on the reversal point, an "
            "undamped cycle (tests/test_bead_on_plane.cpp): **not reproduced**. Gross reading: it settles for "
            + ", ".join(f"{c[1]} of {TE_STEPS} alphas at e_n = {c[0]}" for c in te_claim)
            + ", resting on 2b at mg/(alpha k1); t_e depends on alpha, "
            + "; ".join(f"at e_n = {c[0]} smallest {1e3 * c[2][1]:.2f} ms at alpha = {c[2][0]:.3g}, {1e3 * c[3][1]:.2f} ms at alpha = e_n^2"
                        for c in te_claim if c[2] and c[3][1])
            + ". Larger alpha settles sooner up to alpha near 1/2 (**reproduced** there) and later above it (**not "
            "reproduced**: the minimum is near alpha = 1/2, not at the bound; Fig. 6's two values at e_n = 0.95 settle at "
            + " and ".join(f"{1e3 * s['t_e']:.2f} ms ({lab.split(', ')[1]})" for lab, s in bead_rows if lab.startswith("pournin_gross"))
            + ", the opposite of the paper's figure).")
    report.append(line)
    report += ["5. *Eq. (30), 0 < alpha <= 1 - e_n^2.* The paper's own runs (alpha = 0.5, 0.9 at e_n = 0.9) violate it; the "
               "bound under which Eqs. (26)-(27) never give back more than was brought is alpha <= e_n^2 (README), which we "
               "enforce for both readings (a single contact is the same law in both).", "",
               f"Wall time of the figures above: {time.time() - t0:.1f} s ({len(res)} runs).", ""]
    if not a.no_dense:  # the dense scenes: their own script, their section here (figures under OUT/dense)
        t1 = time.time()
        section = dense.main(["--bin", a.bin, "--out", os.path.join(out, "dense"), "--jobs", str(a.jobs)])
        report += [line.replace("](", "](dense/") if line.startswith("![") else line for line in section]
        report += [f"Wall time of the dense scenes: {time.time() - t1:.0f} s.", ""]
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("\n".join(report))
    print(f"wrote {out}/report.md, figures 4-8, t_e(alpha) and the (e_n, alpha) map ({len(res)} runs, {time.time() - t0:.1f} s)")


if __name__ == "__main__":
    main()

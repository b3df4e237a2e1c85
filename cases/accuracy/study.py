#!/usr/bin/env python3
"""Error against run time: a work-precision study of every model and integrator, and of LAMMPS
and LIGGGHTS on the same collisions.

  /usr/bin/python3 cases/accuracy/study.py --out results/accuracy          # full, a few minutes
  /usr/bin/python3 cases/accuracy/study.py --short --out out/accuracy      # the ctest check

For every model of CMakeLists.txt's DEM_MODELS and each integrator policy (--integrator verlet:
velocity Verlet; event: the event-aware policy of src/integrator.hpp) it runs our binaries:

  collision, normal   two grains head on (build/bin/collision-<model>): e_n and t_c
  collision, oblique  a sticky impact on a wall at 35 degrees: e_n, e_t and t_c
  column              the 10-bead column of Sec. IV at l_i = 0 (build/bin/column-<model>):
                      epsilon, against a reference extrapolated here from the finest steps

over a geometric sweep of N = t_c/dt from past the stability limit (--allow-large-dt, each run
beyond the limit says so on stderr and is marked in the CSV) to 2000. A collision's error at N
is the WORST over 16 event phases: dt = t_c/(N + j/16) and first touch at the fraction
frac(0.5 + 0.618 j) of a step (j = 0..15), so touch and release fall everywhere in the step; a
single t_c/dt can be lucky (with N an integer and the touch phase fixed the two events'
errors cancel). Each run's own wall time (the summary's wall_seconds, the peers' "Loop time")
is recorded.

With `lmp` and `liggghts` installed, the same 16 (dt, gap) pairs per N run through decks
generated here (OUT/decks; gran/hooke/history and hooke/stiffness, nve/sphere, the linear
spring-dashpot calibrated as our viscoelastic model), one process per code and case.

Writes OUT/runs.csv (every run), OUT/envelope.csv (worst over phases, per N), OUT/orders.csv,
OUT/study.json, PNGs (error against wall time and against t_c/dt) and OUT/report.md.
--short: fewer steps sizes, no peers, and asserts the fitted orders and the event policy's
targets (exit status 1 when one fails).
"""
import argparse
import concurrent.futures as cf
import csv
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PHASES = 16
E_N, E_T, T_C, ALPHA = 0.9, 0.9, 1e-4, 0.5
SPEED, ANGLE, RADIUS, DENSITY = 0.2, 35.0, 0.005, 2500.0
MU = {"viscoelastic": "inf"}  # sticky; the others: a large finite mu (README: Walton's mu = inf)
MU_DEFAULT = "1e3"
INTEGRATORS = ("verlet", "event")


def models_of_cmake():
    text = open(os.path.join(ROOT, "CMakeLists.txt")).read()
    block = re.search(r"set\(DEM_MODELS(.*?)\)", text, re.S).group(1)
    return [m.split(":")[0] for m in block.split()]


def duration_target(model):
    """Contact duration the calibration gives: t_c, or the paper's model's derived t_c/2 + t_a + t_b
    (README, item 6)."""
    if not model.startswith("pournin"):
        return T_C
    e2, a = E_N * E_N, ALPHA
    w1 = math.pi / T_C
    b = (1 - 2 * a + a * e2) / (e2 - a)
    r = (1 - e2) / (1 - a)
    ta = math.acos(a * (1 - e2) / (1 - a)) / (w1 * math.sqrt(b))
    tb = math.atan(math.sqrt(a) * r / math.sqrt(e2 - a * r * r)) / (w1 * math.sqrt(a))
    return T_C / 2 + ta + tb


def phase_set(n):
    """The 16 (dt, touch phase) pairs of step count n."""
    return [(T_C / (n + j / PHASES), math.fmod(0.5 + 0.6180339887498949 * j, 1.0)) for j in range(PHASES)]


# --- our binaries ------------------------------------------------------------------------
def run_ours(args):
    binary, opts, out = args
    p = subprocess.run([binary] + opts + ["--allow-large-dt", "--out", out], capture_output=True, text=True)
    beyond = "warning:" in p.stderr
    if p.returncode != 0:
        return {"ok": False, "beyond_limit": beyond, "message": p.stderr.strip().splitlines()[-1:] or [""]}
    with open(os.path.join(out, "summary.json")) as f:
        s = json.load(f)
    s["ok"] = True
    s["beyond_limit"] = beyond
    return s


def collision_job(bin_dir, model, integ, case, n, tmp):
    """One process runs the 16 phases of N (--phases: the same set as phase_set)."""
    opts = ["--speed", repr(SPEED), "--e-n", repr(E_N), "--e-t", repr(E_T), "--t-c", repr(T_C),
            "--alpha", repr(ALPHA), "--radius", repr(RADIUS), "--density", repr(DENSITY),
            "--dt", repr(T_C / n), "--phases", str(PHASES), "--integrator", integ]
    if case == "oblique":
        opts += ["--wall", "--angle", repr(ANGLE), "--mu", MU.get(model, MU_DEFAULT)]
    else:
        opts += ["--mu", "0.5"]
    return (os.path.join(bin_dir, f"collision-{model}"), opts, os.path.join(tmp, f"{model}_{integ}_{case}_{n:g}"))


def column_job(bin_dir, model, integ, n, tmp):
    opts = ["--gap", "0", "--e-n", repr(E_N), "--t-c", repr(T_C), "--alpha", repr(ALPHA), "--dt", repr(T_C / n),
            "--integrator", integ]
    return (os.path.join(bin_dir, f"column-{model}"), opts, os.path.join(tmp, f"column_{model}_{integ}_{n:g}"))


# --- peers: decks generated here -----------------------------------------------------------
def viscoelastic_coefficients(m_eff, m_t):
    """Our viscoelastic calibration (Eq. 22, models/viscoelastic.hpp) in the peers' terms:
    F_n = K_n xi + m_eff gamma_n xi', F_t = K_t xi_t + m_eff gamma_t xi_t'."""
    ln_n, ln_t = math.log(E_N), math.log(E_T)
    kn = (math.pi ** 2 + ln_n ** 2) / T_C ** 2
    kt = (math.pi ** 2 + ln_t ** 2) / T_C ** 2
    cn, ct = -2 * ln_n / T_C, -2 * ln_t / T_C
    return kn * m_eff, kt * m_t, cn, ct * m_t / m_eff


def peer_block(code, case, n, j, dt, phase, dump):
    m = DENSITY * 4.0 / 3.0 * math.pi * RADIUS ** 3
    R = RADIUS
    t_touch = 0.25 * T_C + phase * dt
    steps = int(math.ceil((t_touch + 1.6 * T_C) / dt)) + 2
    if case == "normal":
        kn, kt, gn, gt = viscoelastic_coefficients(0.5 * m, 2.0 / 7.0 * 0.5 * m)
        v1, v2 = 0.5 * SPEED, -0.5 * SPEED  # grain 1 at -x moving +x
        x1, x2 = -R - v1 * t_touch, R - v2 * t_touch
        atoms = [(x1, 0.0, v1, 0.0), (x2, 0.0, v2, 0.0)]
        xmu = 0.5
    else:
        kn, kt, gn, gt = viscoelastic_coefficients(m, 2.0 / 7.0 * m)
        th = math.radians(ANGLE)
        vx, vy = -SPEED * math.cos(th), SPEED * math.sin(th)
        atoms = [(R - vx * t_touch, 0.0 - vy * t_touch, vx, vy)]
        xmu = 1e4  # LAMMPS's largest; "sticky"
    L = []
    L.append(f"# block {case} N={n:g} j={j}: dt = t_c/(N + j/16), first touch at t_c/4 + {phase:.6f} dt")
    if code == "lammps":
        L += ["units si", "atom_style sphere", "atom_modify map array", "boundary f f f", "newton off",
              "comm_modify vel yes"]
    else:
        L += ["atom_style granular", "atom_modify map array", "boundary f f f", "newton off",
              "communicate single vel yes", "units si"]
    L += ["region box block -0.1 0.1 -0.1 0.1 -0.1 0.1 units box", "create_box 1 box"]
    for (x, y, _, _) in atoms:
        L.append(f"create_atoms 1 single {x!r} {y!r} 0.0 units box")
    L += [f"set atom * diameter {2 * R!r}", f"set atom * density {DENSITY!r}"]
    for k, (_, _, vx, vy) in enumerate(atoms, 1):
        L += [f"group g{k} id {k}", f"velocity g{k} set {vx!r} {vy!r} 0.0 units box"]
    if code == "lammps":
        style = f"gran/hooke/history {kn!r} {kt!r} {gn!r} {gt!r} {xmu!r} 1"
        L += [f"pair_style {style}", "pair_coeff * *"]
        if case == "oblique":
            L.append(f"fix w all wall/gran hooke/history {kn!r} {kt!r} {gn!r} {gt!r} {xmu!r} 1 xplane 0.0 NULL")
    else:
        L += ["hard_particles yes",
              f"fix m1 all property/global kn peratomtypepair 1 {kn!r}",
              f"fix m2 all property/global kt peratomtypepair 1 {kt!r}",
              f"fix m3 all property/global gamman peratomtypepair 1 {gn!r}",
              f"fix m4 all property/global gammat peratomtypepair 1 {gt!r}",
              f"fix m5 all property/global coefficientFriction peratomtypepair 1 {xmu!r}",
              "pair_style gran model hooke/stiffness tangential history", "pair_coeff * *"]
        if case == "oblique":
            L.append("fix w all wall/gran model hooke/stiffness tangential history primitive type 1 xplane 0.0")
    L += ["neighbor 0.002 bin", "neigh_modify delay 0", "fix integ all nve/sphere", f"timestep {dt!r}",
          "thermo 1000000000",
          f"dump d all custom {steps} {dump} id x y z vx vy vz omegax omegay omegaz"]
    fmt = "%d" + " %.17g" * 9
    L.append(f"dump_modify d sort id format float %.17g" if code == "lammps" else f'dump_modify d sort id format "{fmt}"')
    L += [f"run {steps}", "undump d", "clear", ""]
    return "\n".join(L), steps, t_touch


def read_last_frame(path, natoms):
    with open(path) as f:
        lines = f.read().strip().splitlines()
    rows = [list(map(float, l.split())) for l in lines[-natoms:]]
    return sorted(rows, key=lambda r: r[0])


def peer_measure(case, rows, t_end, t_touch):
    R = RADIUS
    if case == "normal":
        a, b = rows
        d = [b[1] - a[1], b[2] - a[2], b[3] - a[3]]
        v = [b[4] - a[4], b[5] - a[5], b[6] - a[6]]
        dv2 = sum(x * x for x in v)
        dd = sum(x * y for x, y in zip(d, v))
        c = sum(x * x for x in d) - 4 * R * R
        sigma = c / (dd + math.sqrt(max(dd * dd - dv2 * c, 0.0)))
        u = [x - sigma * y for x, y in zip(d, v)]
        nu = math.sqrt(sum(x * x for x in u))
        u = [x / nu for x in u]
        e_n = sum(x * y for x, y in zip(v, u)) / SPEED
        return {"e_n": e_n, "e_t": float("nan"), "t_c": t_end - sigma - t_touch}
    (g,) = rows
    x, vx, vy, wz = g[1], g[4], g[5], g[9]
    th = math.radians(ANGLE)
    sigma = (x - R) / vx
    e_n = vx / (SPEED * math.cos(th))
    vt_in = SPEED * math.sin(th)
    vt_out = vy - R * wz  # contact point of a grain on the plane x = 0: v + w x (-R e_x)
    return {"e_n": e_n, "e_t": -vt_out / vt_in, "t_c": t_end - sigma - t_touch}


def run_peer_sweep(code, exe, case, ns, out):
    os.makedirs(os.path.join(out, "decks", f"{code}_{case}"), exist_ok=True)
    blocks, meta = [], []
    for n in ns:
        for j, (dt, ph) in enumerate(phase_set(n)):
            dump = os.path.join(out, "decks", f"{code}_{case}", f"n{n:g}_{j}.dump")
            text, steps, t_touch = peer_block(code, case, n, j, dt, ph, dump)
            blocks.append(text)
            meta.append((n, j, dt, steps, t_touch, dump))
    deck = os.path.join(out, "decks", f"in.{code}_{case}")
    with open(deck, "w") as f:
        f.write(f"# generated by cases/accuracy/study.py: {code}, {case} collision, {len(blocks)} runs\n")
        f.write("\n".join(blocks))
    p = subprocess.run([exe, "-in", deck, "-log", "none"], capture_output=True, text=True,
                       env=dict(os.environ, OMP_NUM_THREADS="1"), cwd=os.path.dirname(deck))
    if p.returncode != 0:
        raise RuntimeError(f"{code} failed on {deck}: {(p.stdout + p.stderr)[-600:]}")
    loops = [float(x) for x in re.findall(r"Loop time of ([0-9.eE+-]+) on", p.stdout)]
    if len(loops) != len(meta):
        raise RuntimeError(f"{code}: {len(loops)} loop times for {len(meta)} runs")
    rows = []
    for (n, j, dt, steps, t_touch, dump), seconds in zip(meta, loops):
        r = peer_measure(case, read_last_frame(dump, 2 if case == "normal" else 1), steps * dt, t_touch)
        r.update({"code": code, "model": "linear spring-dashpot", "integrator": "velocity Verlet (nve/sphere)",
                  "case": case, "N": n, "phase": j, "dt": dt, "steps": steps, "wall_seconds": seconds,
                  "ok": all(math.isfinite(r[k]) for k in ("e_n", "t_c")), "beyond_limit": False})
        rows.append(r)
    return rows


# --- analysis --------------------------------------------------------------------------------
def fit_order(ns, errs, lo, hi):
    pts = [(math.log(n), math.log(e)) for n, e in zip(ns, errs) if lo <= n <= hi and e and e > 0 and math.isfinite(e)]
    if len(pts) < 2:
        return float("nan")
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    sxy = sum((p[0] - mx) * (p[1] - my) for p in pts)
    return -sxy / sxx  # error ~ N^-p


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "bin"))
    ap.add_argument("--out", default="results/accuracy")
    ap.add_argument("--short", action="store_true", help="N = 50 .. 400, no peers, assert the orders (ctest)")
    ap.add_argument("--models", default=",".join(models_of_cmake()))
    ap.add_argument("--peers", default="lammps,liggghts", help="comma-separated, or none")
    ap.add_argument("--jobs", type=int, default=2, help="runs at once (2 cores here)")
    a = ap.parse_args()

    def fail(msg):
        print(f"error: {msg}", file=sys.stderr)
        sys.exit(2)

    models = [m for m in a.models.split(",") if m]
    known = models_of_cmake()
    for m in models:
        if m not in known:
            fail(f"--models = {m} is out of range: allowed {', '.join(known)}")
        for case in ("collision", "column"):
            if not os.access(os.path.join(a.bin, f"{case}-{m}"), os.X_OK):
                fail(f"--bin = {a.bin}: {case}-{m} is not built")
    if a.jobs < 1:
        fail(f"--jobs = {a.jobs} is out of range: allowed >= 1")
    exe = {"lammps": "lmp", "liggghts": "liggghts"}
    peers = []
    for p in ([] if a.peers == "none" or a.short else a.peers.split(",")):
        if p not in exe:
            fail(f"--peers = {p} is out of range: allowed lammps, liggghts or none")
        if shutil.which(exe[p]) is None:
            print(f"note: {exe[p]} is not installed, {p} is left out", file=sys.stderr)
        else:
            peers.append(p)

    if a.short:
        ns = [50.0, 100.0, 200.0, 400.0]
        column_ns = [25.0, 50.0, 100.0, 200.0, 400.0]
        column_refs = [800.0, 1600.0, 3200.0]
        fit_lo, fit_hi = 50, 400
    else:
        # 1.5625 * 2^k: past the stability limit (omega dt = 2 is t_c/dt = 1.6 for the viscoelastic
        # model, higher for the stiffer unloading branches) to 2000
        ns = [1.5625 * 2 ** k for k in range(11)] + [2000.0]
        column_ns = ns
        column_refs = [4000.0, 8000.0]
        fit_lo, fit_hi = 50, 800
    out = os.path.abspath(a.out)
    tmp = os.path.join(out, "runs")  # the study's own scratch: cleared, since the cases refuse
    shutil.rmtree(tmp, ignore_errors=True)  # to write over earlier results (a rerun would fail)
    os.makedirs(tmp, exist_ok=True)
    started = time.time()
    load0 = os.getloadavg()

    # Our runs.
    jobs, keys = [], []
    for m in models:
        for integ in INTEGRATORS:
            for case in ("normal", "oblique"):
                for n in ns:
                    jobs.append(collision_job(a.bin, m, integ, case, n, tmp))
                    keys.append(("ours", m, integ, case, n, None))
            for n in sorted(set(column_ns + column_refs)):
                jobs.append(column_job(a.bin, m, integ, n, tmp))
                keys.append(("ours", m, integ, "column", n, 0))
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        results = list(pool.map(run_ours, jobs))
    ours_seconds = time.time() - started
    rows = []
    for (code, m, integ, case, n, _), r in zip(keys, results):
        base = {"code": code, "model": m, "integrator": integ, "case": case, "N": n, "ok": r["ok"],
                "beyond_limit": r["beyond_limit"], "message": " ".join(r.get("message", []))}
        if case == "column":
            rows.append(dict(base, phase=0, dt=T_C / n, steps=r.get("steps"), wall_seconds=r.get("wall_seconds"),
                             epsilon=r.get("epsilon"), energy_balance_error=r.get("energy_balance_error")))
        elif not r["ok"]:
            rows += [dict(base, phase=j, dt=dt) for j, (dt, _) in enumerate(phase_set(n))]
        else:
            for j, q in enumerate(r["phases"]):
                rows.append(dict(base, phase=j, dt=q["dt"], touch_phase=q["touch_phase"], steps=q["steps"],
                                 wall_seconds=q["wall_seconds"], e_n=q["e_n"], e_t=q["e_t"], t_c=q["t_c"]))

    # Peers.
    peer_seconds = {}
    for p in peers:
        t0 = time.time()
        for case in ("normal", "oblique"):
            rows += run_peer_sweep(p, exe[p], case, ns, out)
        peer_seconds[p] = time.time() - t0

    # Column reference: Richardson from the finest steps, per (model, integrator); the two
    # integrators' references agree to the figure reported.
    column_ref = {}
    for m in models:
        refs = {}
        for integ in INTEGRATORS:
            eps = {r["N"]: r["epsilon"] for r in rows if r["code"] == "ours" and r["model"] == m and r["integrator"] == integ
                   and r["case"] == "column" and r["ok"]}
            f = [eps[n] for n in column_refs]
            if len(f) == 3:
                d1, d2 = f[1] - f[0], f[2] - f[1]
                p = math.log(abs(d1 / d2), column_refs[1] / column_refs[0]) if d2 != 0 and d1 != 0 else 2.0
                p = min(max(p, 0.5), 4.0)
            else:
                p = 2.0 if integ == "event" else 1.0
            lo, hi = column_refs[-2], column_refs[-1]
            refs[integ] = eps[hi] + (eps[hi] - eps[lo]) / ((hi / lo) ** p - 1)
        ref = refs.get("event", next(iter(refs.values())))
        column_ref[m] = {"reference": ref, "by_integrator": refs, "spread": max(refs.values()) - min(refs.values()),
                         "from_N": column_refs}

    # Envelopes: worst over the phases.
    env = []
    groups = {}
    for r in rows:
        groups.setdefault((r["code"], r["model"], r["integrator"], r["case"], r["N"]), []).append(r)
    for (code, m, integ, case, n), rs in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][2], kv[0][3], kv[0][4])):
        if case == "column" and n in column_refs:
            continue
        ok = all(r["ok"] for r in rs)
        wall = sum(r["wall_seconds"] or 0 for r in rs) / len(rs)
        e = {"code": code, "model": m, "integrator": integ, "case": case, "N": n, "runs": len(rs), "ok": ok,
             "beyond_limit": any(r["beyond_limit"] for r in rs), "wall_seconds": wall}
        if case == "column":
            e["err_epsilon"] = abs(rs[0]["epsilon"] - column_ref[m]["reference"]) if ok else float("nan")
        else:
            tgt = duration_target(m) if code == "ours" else T_C
            e["err_e_n"] = max(abs(r["e_n"] - E_N) for r in rs) if ok else float("nan")
            e["err_t_c"] = max(abs(r["t_c"] / tgt - 1) for r in rs) if ok else float("nan")
            if case == "oblique":
                e["err_e_t"] = max(abs(r["e_t"] - E_T) for r in rs) if ok else float("nan")
        env.append(e)

    quantities = {"normal": ["err_e_n", "err_t_c"], "oblique": ["err_e_n", "err_e_t", "err_t_c"], "column": ["err_epsilon"]}
    curves = sorted({(e["code"], e["model"], e["integrator"]) for e in env})
    orders = []
    for (code, m, integ) in curves:
        for case, qs in quantities.items():
            es = [e for e in env if (e["code"], e["model"], e["integrator"], e["case"]) == (code, m, integ, case)]
            if not es:
                continue
            for q in qs:
                lo, hi = (fit_lo, fit_hi) if case != "column" else (25, fit_hi)
                p = fit_order([e["N"] for e in es], [e[q] for e in es], lo, hi)
                at = {int(n): next((e[q] for e in es if e["N"] == n), None) for n in (50, 200)}
                orders.append({"code": code, "model": m, "integrator": integ, "case": case, "quantity": q[4:],
                               "order": p, "fit_N": [lo, hi], "err_at_50": at[50], "err_at_200": at[200]})

    total = time.time() - started
    doc = {"short": a.short, "N": ns, "phases": PHASES, "targets": {"e_n": E_N, "e_t": E_T, "t_c": T_C, "alpha": ALPHA},
           "column_reference": column_ref, "orders": orders, "wall_seconds": total, "ours_seconds": ours_seconds,
           "peer_seconds": peer_seconds, "jobs": a.jobs, "cpus": os.cpu_count(), "load_average_start": load0,
           "load_average_end": os.getloadavg(), "host": os.uname().nodename}
    with open(os.path.join(out, "study.json"), "w") as f:
        json.dump(doc, f, indent=1)
    for name, data in (("runs.csv", rows), ("envelope.csv", env), ("orders.csv", orders)):
        fields = []
        for d in data:
            for k in d:
                if k not in fields:
                    fields.append(k)
        with open(os.path.join(out, name), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            w.writerows(data)
    plots(out, env, quantities)
    report(out, doc, env, orders, models)
    print(f"study: {len(rows)} runs in {total:.0f} s (ours {ours_seconds:.0f} s, peers "
          + ", ".join(f"{p} {s:.0f} s" for p, s in peer_seconds.items()) + f"); report {os.path.join(out, 'report.md')}")

    if a.short:
        sys.exit(0 if check_short(orders) else 1)
    if peers:
        for p in peers:
            o = next(o for o in orders if o["code"] == p and o["case"] == "normal" and o["quantity"] == "e_n")
            print(f"{p}: normal e_n worst error {o['err_at_50']:.3g} at t_c/dt = 50, {o['err_at_200']:.3g} at 200")


def check_short(orders):
    """The fitted orders and the event policy's targets (issue 8)."""
    ok = True

    def get(m, integ, case, q):
        return next(o for o in orders if (o["code"], o["model"], o["integrator"], o["case"], o["quantity"]) == ("ours", m, integ, case, q))

    def expect(cond, what):
        nonlocal ok
        print(("ok      " if cond else "FAILED  ") + what)
        ok = ok and cond

    for o in orders:
        if o["code"] != "ours" or o["case"] == "column":
            continue
        first = o["model"] == "viscoelastic" and o["integrator"] == "verlet" and o["quantity"] in ("e_n", "e_t")
        want = 1.0 if first else 2.0
        expect(abs(o["order"] - want) < 0.3,
               f"{o['model']} {o['integrator']} {o['case']} {o['quantity']}: order {o['order']:.2f} (expected {want:g} +- 0.3)")
    for case in ("normal", "oblique"):
        for q in ("e_n",) + (("e_t",) if case == "oblique" else ()):
            o = get("viscoelastic", "event", case, q)
            expect(o["err_at_50"] <= 3.7e-4, f"viscoelastic event {case} {q}: worst error at t_c/dt = 50 is {o['err_at_50']:.3g} <= 3.7e-4")
            expect(o["err_at_200"] <= 2.5e-5, f"viscoelastic event {case} {q}: worst error at t_c/dt = 200 is {o['err_at_200']:.3g} <= 2.5e-5")
    return ok


STYLE = {"verlet": "-", "event": "-"}
COLORS = {"viscoelastic": "tab:blue", "walton": "tab:orange", "pournin": "tab:green", "pournin_gross": "tab:red",
          "lammps": "black", "liggghts": "tab:gray"}


def plots(out, env, quantities):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("note: matplotlib is missing, no PNG", file=sys.stderr)
        return
    for case, qs in quantities.items():
        for q in qs:
            for xkey, xlabel, fname in (("N", "t_c / dt", "vs_steps"), ("wall_seconds", "wall time per run (s)", "vs_time")):
                fig, ax = plt.subplots(figsize=(7, 5))
                curves = sorted({(e["code"], e["model"], e["integrator"]) for e in env if e["case"] == case and q in e})
                for (code, m, integ) in curves:
                    es = [e for e in env if (e["code"], e["model"], e["integrator"], e["case"]) == (code, m, integ, case)
                          and e["ok"] and e.get(q) and e[q] > 0]
                    if not es:
                        continue
                    xs = [e[xkey] for e in es]
                    ys = [e[q] for e in es]
                    if code == "ours":
                        ax.loglog(xs, ys, ("-" if integ == "event" else ":"), marker="o" if integ == "event" else "s",
                                  ms=3, color=COLORS[m], label=f"{m}, {integ}")
                    else:
                        ax.loglog(xs, ys, "--", marker="^", ms=3, color=COLORS[code], label=f"{code} (hooke, nve/sphere)")
                ax.set_xlabel(xlabel)
                ax.set_ylabel(f"worst |error| of {q[4:]} over {PHASES} event phases" if case != "column" else "|epsilon - reference|")
                ax.set_title(f"{case}: {q[4:]}")
                ax.grid(True, which="both", alpha=0.3)
                ax.legend(fontsize=7)
                fig.tight_layout()
                fig.savefig(os.path.join(out, f"{case}_{q[4:]}_{fname}.png"), dpi=110)
                plt.close(fig)


def report(out, doc, env, orders, models):
    L = ["# Error against run time: the study", "",
         f"Generated by `cases/accuracy/study.py{' --short' if doc['short'] else ''}` in {doc['wall_seconds']:.0f} s "
         f"({doc['jobs']} runs at once on {doc['cpus']} cores, load average {doc['load_average_start'][0]:.1f} at the start, "
         f"{doc['load_average_end'][0]:.1f} at the end; ours {doc['ours_seconds']:.0f} s, peers "
         + ", ".join(f"{p} {s:.0f} s" for p, s in doc["peer_seconds"].items()) + ").",
         f"Targets e_n = {E_N}, e_t = {E_T}, t_c = {T_C} s (paper's model: its derived duration "
         f"{duration_target('pournin'):.6g} s), alpha = {ALPHA}; errors are the worst over {doc['phases']} event phases per N.", "",
         "## Fitted orders (error ~ (dt/t_c)^p) and worst errors", "",
         "| code | model | integrator | case | quantity | order p | fit over t_c/dt | error at 50 | error at 200 |",
         "|---|---|---|---|---|---|---|---|---|"]
    def g(x):
        return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.2e}"
    for o in orders:
        L.append(f"| {o['code']} | {o['model']} | {o['integrator']} | {o['case']} | {o['quantity']} | {o['order']:.2f} | "
                 f"{o['fit_N'][0]:g} .. {o['fit_N'][1]:g} | {g(o['err_at_50'])} | {g(o['err_at_200'])} |")
    L += ["", "## Column reference (epsilon at l_i = 0, Richardson from the finest steps)", "",
          "| model | reference | verlet's extrapolation | event's extrapolation | from t_c/dt |", "|---|---|---|---|---|"]
    for m, c in doc["column_reference"].items():
        b = c["by_integrator"]
        L.append(f"| {m} | {c['reference']:.10f} | {b.get('verlet', float('nan')):.10f} | {b.get('event', float('nan')):.10f} | "
                 f"{', '.join(f'{n:g}' for n in c['from_N'])} |")
    L += ["", "## Large steps (run with --allow-large-dt): worst e_n error of the head-on collision", "",
          "Without --allow-large-dt the cases refuse omega dt > 0.3; 'failed' is a run that stopped with an error "
          "(grains through each other, non-finite). Columns: t_c/dt.", ""]
    small = sorted({e["N"] for e in env if e["code"] == "ours" and e["N"] <= 25})
    L += ["| model | integrator | refused without the option up to | " + " | ".join(f"{n:g}" for n in small) + " |",
          "|---|---|---|" + "---|" * len(small)]
    for m in models:
        for integ in INTEGRATORS:
            es = {e["N"]: e for e in env if e["code"] == "ours" and e["model"] == m and e["integrator"] == integ and e["case"] == "normal"}
            beyond = [n for n, e in es.items() if e["beyond_limit"]]
            cells = [("failed" if not es[n]["ok"] else f"{es[n]['err_e_n']:.2g}") if n in es else "-" for n in small]
            L.append(f"| {m} | {integ} | {max(beyond) if beyond else '-'} | " + " | ".join(cells) + " |")
    L += ["", "## Figures", ""]
    for case, qs in (("normal", ["e_n", "t_c"]), ("oblique", ["e_n", "e_t", "t_c"]), ("column", ["epsilon"])):
        for q in qs:
            L.append(f"![{case} {q} against t_c/dt]({case}_{q}_vs_steps.png) ![{case} {q} against wall time]({case}_{q}_vs_time.png)")
    L += ["", "Data: `runs.csv` (every run), `envelope.csv` (worst over phases), `orders.csv`, `study.json`; peers' decks in `decks/`."]
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("\n".join(L) + "\n")


if __name__ == "__main__":
    main()

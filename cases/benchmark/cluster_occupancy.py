#!/usr/bin/python3
"""Would cluster-pair lists (GROMACS's SIMD layout) suit this bed? Lane occupancy, measured.

  /usr/bin/python3 cases/benchmark/cluster_occupancy.py [bed.data]   (numpy: Debian python3-numpy)

Grains sorted along a Morton curve (the engine orders its cells along one), grouped in clusters of C
consecutive grains; a cluster pair is listed when any of its grain pairs is a candidate
(distance < reach + skin, skin 0.1 d as in the benchmark; periodic in x and y). A SIMD kernel
over cluster pairs evaluates C x C lanes per listed pair (C (C - 1) / 2 within a cluster);
occupancy is the share of those lanes holding a candidate, and a contact. Prints one line per C.
"""
import os
import sys
from collections import defaultdict

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
bed = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(ROOT), "shared", "bench",
                                                         "bed_settled_20000.data")
rows, box, section = [], {}, None
for line in open(bed):
    t = line.split()
    if len(t) >= 4 and t[3] in ("xhi", "yhi", "zhi"):
        box[t[3][0]] = (float(t[0]), float(t[1]))
    elif line.startswith("Atoms"):
        section = "atoms"
    elif line.startswith("Velocities"):
        break
    elif section == "atoms" and len(t) >= 7:
        rows.append([float(t[2]), float(t[4]), float(t[5]), float(t[6])])
a = np.array(rows)
R, x = a[:, 0] / 2, a[:, 1:4]
n = len(x)
Lx, Ly = box["x"][1] - box["x"][0], box["y"][1] - box["y"][0]
skin = 0.1 * 2 * R.mean()


def morton(p, bits=10):
    q = ((p - p.min(0)) / (np.ptp(p, 0) + 1e-300) * (2**bits - 1)).astype(np.int64)
    code = np.zeros(len(p), np.int64)
    for b in range(bits):
        for k in range(3):
            code |= ((q[:, k] >> b) & 1) << (3 * b + k)
    return code


order = np.argsort(morton(x))
x, R = x[order], R[order]
reach_max = 2 * R.max() + skin
nx, ny = max(1, int(Lx // reach_max)), max(1, int(Ly // reach_max))
cells = defaultdict(list)
for i in range(n):
    cells[(int((x[i, 0] - box["x"][0]) / (Lx / nx)) % nx, int((x[i, 1] - box["y"][0]) / (Ly / ny)) % ny,
           int(np.floor((x[i, 2] - box["z"][0]) / reach_max)))].append(i)
cand, cont = [], []
for (cx, cy, cz), members in cells.items():
    seen = set()
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                key = ((cx + dx) % nx, (cy + dy) % ny, cz + dz)
                if key in seen or key not in cells:
                    continue
                seen.add(key)
                for i in members:
                    for j in cells[key]:
                        if j <= i:
                            continue
                        d = x[j] - x[i]
                        d[0] -= Lx * np.round(d[0] / Lx)
                        d[1] -= Ly * np.round(d[1] / Ly)
                        r, reach = np.sqrt(d @ d), R[i] + R[j]
                        if r < reach + skin:
                            cand.append((i, j))
                            if r < reach:
                                cont.append((i, j))
print(f"{n} grains: {len(cand) / n:.2f} candidate pairs and {len(cont) / n:.2f} contacts per grain")
for C in (2, 4, 8):
    pairs = {(min(i // C, j // C), max(i // C, j // C)) for i, j in cand}
    lanes = sum(C * (C - 1) // 2 if I == J else C * C for I, J in pairs)
    print(f"clusters of {C}: {len(pairs) / (n / C):.1f} cluster pairs per cluster, {lanes / n:.1f} lanes per grain, "
          f"{100 * len(cand) / lanes:.0f} % of lanes a candidate, {100 * len(cont) / lanes:.0f} % a contact")

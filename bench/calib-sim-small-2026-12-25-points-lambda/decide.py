#!/usr/bin/python3
# The deciding run of the calibration sweep (issue 43 item 5): the primary pair's WAM arm
# (WAM-3D-Flow + wild human) under points=scene (folder D_scene_primary, with BC + wild human)
# and under points=all (the study's; folder A_all_l1, run E), same data, same training seeds,
# the same 100 calib episodes per seed. Paired t over the 4 seeds (df 3) on per-seed success.
# Usage: decide.py SWEEP_DIR
import csv, sys, math, os
from statistics import mean, stdev
SWEEP = sys.argv[1] if len(sys.argv) > 1 else "."
T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571}
def rates(folder, arm):
    out = []
    for k in range(4):
        name = arm if k == 0 else f"{arm}_s{k}"
        rows = list(csv.DictReader(open(os.path.join(SWEEP, folder, "eval", f"{name}_calib", "episodes.csv"))))
        out.append(mean(int(r['success']) for r in rows))
    return out
def t_two_sided_p(t, df):  # numerical integral of Student's t density
    f = lambda x: math.gamma((df + 1) / 2) / (math.sqrt(df * math.pi) * math.gamma(df / 2)) * (1 + x * x / df) ** (-(df + 1) / 2)
    a, n = abs(t), 20000
    h = a / n
    area = sum(f((i + 0.5) * h) for i in range(n)) * h
    return max(0.0, 1 - 2 * area)
def paired(a, b):
    d = [x - y for x, y in zip(a, b)]
    n = len(d); m = mean(d); s = stdev(d); h = T975[n - 1] * s / math.sqrt(n)
    t = m / (s / math.sqrt(n))
    return m, m - h, m + h, t, t_two_sided_p(t, n - 1)
scene = rates("D_scene_primary", "wam_flow3d_wild")
bc = rates("D_scene_primary", "bc_wild")
full = rates("A_all_l1", "wam_flow3d_wild")
print("| arm | points | per-seed success | mean |\n|---|---|---|---|")
for label, pts, r in [("WAM-3D-Flow + wild human", "all (the study's)", full), ("WAM-3D-Flow + wild human", "scene", scene),
                      ("BC + wild human", "(no world head)", bc)]:
    print(f"| {label} | {pts} | {', '.join(f'{x:.2f}' for x in r)} | {mean(r):.3f} |")
print("\n| comparison (same seeds, same episodes) | effect [95 %, 4 seeds] | t | p |\n|---|---|---|---|")
for label, a, b in [("WAM-3D-Flow + wild: scene - all", scene, full), ("primary at all: WAM - BC", full, bc),
                    ("primary at scene: WAM - BC", scene, bc)]:
    m, lo, hi, t, p = paired(a, b)
    print(f"| {label} | {m:+.3f} [{lo:+.3f}, {hi:+.3f}] | {t:+.2f} | {p:.3f} |")

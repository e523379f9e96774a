#!/usr/bin/python3
# Paired comparisons of the calibration sweep (issue 43 item 5): per training seed k, the same
# arm x seed in two settings (same data, same training seed, same 100 calib episodes), and the two
# arms within a setting. Paired t over seeds (df = n-1) on per-seed success rates.
# Usage: cross.py SWEEP_DIR (the folder run.sh wrote: one study folder per setting).
import csv, sys, math, os
from statistics import mean, stdev
SWEEP = sys.argv[1] if len(sys.argv) > 1 else "."
T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365}
def rates(folder, arm):
    out = []
    for k in range(4):
        name = arm if k == 0 else f"{arm}_s{k}"
        p = os.path.join(SWEEP, folder, "eval", f"{name}_calib", "episodes.csv")
        if not os.path.exists(p): return None
        rows = list(csv.DictReader(open(p)))
        out.append(mean(int(r['success']) for r in rows))
    return out
def paired(a, b):
    d = [x - y for x, y in zip(a, b)]
    n = len(d); m = mean(d); s = stdev(d); h = T975[n - 1] * s / math.sqrt(n)
    t = m / (s / math.sqrt(n)) if s > 0 else float('inf')
    return m, m - h, m + h, t
settings = [s for s in ["A_all_l1", "B_scene_l1", "C_scene_l03"] if rates(s, "wam_flow3d_robot")]
arms = {"wam_flow3d_wild_world": "world channel only", "wam_flow3d_robot": "robot-only WAM"}
print("| setting | arm | per-seed success | mean |\n|---|---|---|---|")
R = {}
for s in settings:
    for a, label in arms.items():
        r = rates(s, a); R[s, a] = r
        print(f"| {s} | {label} | {', '.join(f'{x:.2f}' for x in r)} | {mean(r):.3f} |")
print("\n| comparison (paired over 4 seeds) | diff | 95 % CI | t (df 3) |\n|---|---|---|---|")
for s in settings:
    m, lo, hi, t = paired(R[s, "wam_flow3d_wild_world"], R[s, "wam_flow3d_robot"])
    print(f"| {s}: world only - robot-only WAM | {m:+.3f} | [{lo:+.3f}, {hi:+.3f}] | {t:.2f} |")
for a, label in arms.items():
    for s in settings[1:]:
        m, lo, hi, t = paired(R[s, a], R[settings[0], a])
        print(f"| {label}: {s} - {settings[0]} | {m:+.3f} | [{lo:+.3f}, {hi:+.3f}] | {t:.2f} |")

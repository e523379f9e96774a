#!/usr/bin/env bash
# Installs, builds and runs the main job on its embedded default: the simulator study at the
# `sim-small` preset (collect robot + human demos in MuJoCo, train the core arms -- robot-only BC,
# BC + wild human, WAM-3D-Flow + wild human on 8 training seeds each and the one-factor controls on
# 4 -- evaluate every arm x seed on 100 episodes of the id and wide splits, the blind baseline, and
# write study/sim-small-cup-on-saucer/report.md with paired effects over seeds). Several hours on a
# 2-core CPU (bench/RESULTS.md has the measured costs); `--pilot` first measures the variances that
# size it. Resumable: a rerun skips finished stages. Extra arguments go to `egowam study`
# (e.g. --preset smoke for a 2-minute pipeline check, --pilot, --arms heads|ablation|all).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/build.sh"
build="${EGOWAM_BUILD_DIR:-$root/build}"
cd "$root"
preset=(--preset sim-small)
for arg in "$@"; do
  case "$arg" in --preset|--preset=*) preset=() ;; esac
done
"$build/bin/egowam" study "${preset[@]}" "$@"

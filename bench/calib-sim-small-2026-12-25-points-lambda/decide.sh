#!/bin/bash
# Issue 43 deciding run, part 1: the primary pair (WAM-3D-Flow + wild vs BC + wild) at
# points=scene on calibration seeds (split calib), on the sweep's data (run.sh's A_all_l1).
# Usage: decide.sh SWEEP_DIR [EGOWAM] (a copy of the binary and EGOWAM_CONFIG_DIR, as run.sh).
# Ran with the build of 12c7a7b. Then decide_e.sh, then: /usr/bin/python3 decide.py SWEEP_DIR.
set -u
SWEEP=${1:?sweep folder}
B=${2:-egowam}
d=$SWEEP/D_scene_primary
mkdir -p "$d"; [ -e "$d/data" ] || ln -s "$(realpath "$SWEEP/A_all_l1/data")" "$d/data"
echo "== D start $(date +%T)"
"$B" study --preset sim-small --pilot --jobs 2 study.pilot.seeds=4 study.pilot.episodes=100 --out "$d" \
  targets.flow3d.points=scene > "$SWEEP/D_scene_primary.log" 2>&1
echo "== D rc=$? end $(date +%T)"

#!/bin/bash
# Issue 43 deciding run, part 2: WAM-3D-Flow + wild human at points=all (the study's) on the
# same calibration seeds and episodes as decide.sh, in the sweep's folder A_all_l1 (its
# world-channel-only runs are reused: run it with the binary that made them, 64f1c31 here).
# Usage: decide_e.sh SWEEP_DIR [EGOWAM]
set -u
SWEEP=${1:?sweep folder}
B=${2:-egowam}
echo "== E start $(date +%T)"
"$B" study --preset sim-small --pilot --jobs 2 study.primary.a=wam_flow3d_wild study.primary.b=wam_flow3d_wild_world \
  study.pilot.seeds=4 study.pilot.episodes=100 --out "$SWEEP/A_all_l1" targets.flow3d.points=all model.world.lambda=1.0 \
  > "$SWEEP/E_all_primary.log" 2>&1
echo "== E rc=$? end $(date +%T)"

#!/bin/bash
# Issue 43 deciding run, part 2: WAM-3D-Flow + wild human at points=all (the study's) on the
# same calibration seeds and episodes as D, in sweep folder A (its world-channel-only runs are
# reused; binary of the sweep, 64f1c31, that made them).
set -u
export EGOWAM_CONFIG_DIR=/work/calib-bin/configs
B=/work/calib-bin/egowam
echo "== E start $(date +%T)"
$B study --preset sim-small --pilot --jobs 2 study.primary.a=wam_flow3d_wild study.primary.b=wam_flow3d_wild_world \
  study.pilot.seeds=4 study.pilot.episodes=100 --out /work/calib/A_all_l1 targets.flow3d.points=all model.world.lambda=1.0 \
  > /work/calib/E_all_primary.log 2>&1
echo "== E rc=$? end $(date +%T)"

#!/bin/bash
# Issue 43 deciding run: the primary pair (WAM-3D-Flow + wild vs BC + wild) under points=scene
# on calibration seeds (split calib), same data as the sweep. Binary: HEAD 12c7a7b.
set -u
export EGOWAM_CONFIG_DIR=/work/decide-bin/configs
B=/work/decide-bin/egowam
d=/work/calib/D_scene_primary
mkdir -p $d; [ -e $d/data ] || ln -s /work/calib/A_all_l1/data $d/data
echo "== D start $(date +%T)"
$B study --preset sim-small --pilot --jobs 2 study.pilot.seeds=4 study.pilot.episodes=100 --out $d targets.flow3d.points=scene > /work/calib/D_scene_primary.log 2>&1
echo "== D rc=$? end $(date +%T)"

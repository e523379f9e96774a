#!/bin/bash
# Calibration sweep for issue 43 item 5: world-channel-only vs robot-only WAM-3D-Flow on
# calibration seeds (split calib), at (points, lambda) settings. Binary: HEAD 64f1c31.
set -u
export EGOWAM_CONFIG_DIR=/work/calib-bin/configs
B=/work/calib-bin/egowam
common=(study --preset sim-small --pilot --jobs 2 study.primary.a=wam_flow3d_wild_world study.primary.b=wam_flow3d_robot study.pilot.seeds=4 study.pilot.episodes=100)
run() {  # name points lambda
  local d=/work/calib/$1
  mkdir -p $d
  if [ "$1" != A_all_l1 ] && [ ! -e $d/data ]; then ln -s /work/calib/A_all_l1/data $d/data; fi
  echo "== $1 start $(date +%T)"
  $B "${common[@]}" --out $d targets.flow3d.points=$2 model.world.lambda=$3 > /work/calib/$1.log 2>&1
  echo "== $1 rc=$? end $(date +%T)"
}
run A_all_l1 all 1.0
run B_scene_l1 scene 1.0
run C_scene_l03 scene 0.3

#!/bin/bash
# Calibration sweep for issue 43 item 5: world-channel-only vs robot-only WAM-3D-Flow on
# calibration seeds (split calib), at (points, lambda) settings. Usage: run.sh SWEEP_DIR [EGOWAM]
# (EGOWAM: a copy of the binary, so rebuilding the tree does not change a running sweep; set
# EGOWAM_CONFIG_DIR to a copy of configs/ for the same reason). Ran with the build of 64f1c31.
# The settings share the first one's data folder. Then: /usr/bin/python3 cross.py SWEEP_DIR.
set -u
SWEEP=${1:?sweep folder}
B=${2:-egowam}
common=(study --preset sim-small --pilot --jobs 2 study.primary.a=wam_flow3d_wild_world study.primary.b=wam_flow3d_robot study.pilot.seeds=4 study.pilot.episodes=100)
run() {  # name points lambda
  local d=$SWEEP/$1
  mkdir -p "$d"
  if [ "$1" != A_all_l1 ] && [ ! -e "$d/data" ]; then ln -s "$(realpath "$SWEEP/A_all_l1/data")" "$d/data"; fi
  echo "== $1 start $(date +%T)"
  "$B" "${common[@]}" --out "$d" targets.flow3d.points=$2 model.world.lambda=$3 > "$SWEEP/$1.log" 2>&1
  echo "== $1 rc=$? end $(date +%T)"
}
run A_all_l1 all 1.0
run B_scene_l1 scene 1.0
run C_scene_l03 scene 0.3

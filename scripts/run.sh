#!/usr/bin/env bash
# Installs, builds and runs the main job on its embedded default: the simulator study at the
# `sim-small` preset (collect robot + human demos in MuJoCo, pretrain the VAE and DINO
# encoders, prepare world targets, train the eleven core BC and WAM arms, evaluate each on the
# id, wild and ood splits, write study/sim-small-cup-on-saucer/report.md; 58m measured from nothing
# on an idle 2-core CPU, session 14). Resumable: a rerun skips finished stages. Extra arguments go to `egowam study`
# (e.g. --preset smoke for a 2-minute pipeline check, --arms all).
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

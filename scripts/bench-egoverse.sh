#!/usr/bin/env bash
# Import/export speed of EgoVerse Zarr episodes (docs/egoverse.md), for bench/RESULTS.md:
#   scripts/bench-egoverse.sh [frames per episode, default 300] [copies of each episode, default 4] [build dir]
# Writes one Aria and one Eva episode at EgoVerse's 480 x 640 with the Python fixture
# generator (tests/io/zarr/egoverse_fixture.py), copies each `copies` times under new names,
# then times `egowam import-egoverse` with --jobs 1 and 2, and `egowam export-egoverse`.
set -euo pipefail
frames=${1:-300}
copies=${2:-4}
build=${3:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$root/$build/bin/egowam
[ -x "$bin" ] || { echo "bench-egoverse: $bin not built" >&2; exit 1; }
work=$(mktemp -d "${TMPDIR:-/tmp}/egowam-bench-egoverse.XXXXXX")
trap 'rm -rf "$work"' EXIT
echo "bench-egoverse: load $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores, $frames frames x $((2 * copies)) episodes"
/usr/bin/python3 "$root/tests/io/zarr/egoverse_fixture.py" "$work/gen" --frames "$frames" --image-hw 480 640 >/dev/null
rm -f "$work/gen/truth.npz"
mkdir -p "$work/in"
for i in $(seq 1 "$copies"); do
  cp -r "$work/gen/aria_ep.zarr" "$work/in/aria_$i.zarr"
  cp -r "$work/gen/eva_ep.zarr" "$work/in/eva_$i.zarr"
done
echo "input: $(du -sh "$work/in" | cut -f1)"
for jobs in 1 2; do
  start=$EPOCHREALTIME
  "$bin" import-egoverse --zarr "$work/in" --out "$work/ds$jobs" --jobs "$jobs" --overwrite | grep -E '^time' || true
  end=$EPOCHREALTIME
  echo "import --jobs $jobs: $(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.2f", b - a }') s wall"
done
start=$EPOCHREALTIME
"$bin" export-egoverse "$work/ds2" --out "$work/out" --jobs 2 | tail -1
end=$EPOCHREALTIME
echo "export --jobs 2: $(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.2f", b - a }') s wall; output $(du -sh "$work/out" | cut -f1)"

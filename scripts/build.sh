#!/usr/bin/env bash
# Installs missing dependencies, then configures and builds egowam into build/ (incremental).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/setup.sh"
# EGOWAM_BUILD_DIR: the build folder (default build/). EGOWAM_TORCH_DIR: another LibTorch's
# CMake folder (e.g. $(python3 -c 'import torch; print(torch.utils.cmake_prefix_path)')/Torch for
# a CUDA build); default Debian's. EGOWAM_CMAKE_ARGS: more configure arguments. Either of the
# last two (re)configures the folder.
build="${EGOWAM_BUILD_DIR:-$root/build}"
args=(-G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo)
[ -n "${EGOWAM_TORCH_DIR:-}" ] && args+=("-DTorch_DIR=$EGOWAM_TORCH_DIR")
# shellcheck disable=SC2206  # a list of arguments
[ -n "${EGOWAM_CMAKE_ARGS:-}" ] && args+=($EGOWAM_CMAKE_ARGS)
if [ ! -f "$build/build.ninja" ] || [ -n "${EGOWAM_TORCH_DIR:-}${EGOWAM_CMAKE_ARGS:-}" ]; then
  cmake -S "$root" -B "$build" "${args[@]}"
fi
cmake --build "$build" -j "$(nproc)"

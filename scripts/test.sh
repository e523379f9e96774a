#!/usr/bin/env bash
# Installs, builds and runs the tests CI runs: CTest labels `unit` (one area at a time) and
# `integration` (whole pipelines), unit first; `slow` tests are left out.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/build.sh"
build="${EGOWAM_BUILD_DIR:-$root/build}"
ctest --test-dir "$build" -L unit --output-on-failure -j "$(nproc)" "$@"
ctest --test-dir "$build" -L integration --output-on-failure -j "$(nproc)" "$@"

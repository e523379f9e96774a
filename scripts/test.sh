#!/usr/bin/env bash
# Installs, builds and runs the tests CI runs: CTest labels `unit` (one area at a time) and
# `integration` (whole pipelines), in one CTest run so the long integration tests overlap the
# unit tests (the summary lists the time per label); `slow` tests are left out.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/build.sh"
build="${EGOWAM_BUILD_DIR:-$root/build}"
ctest --test-dir "$build" -L '^(unit|integration|slurm)$' --output-on-failure -j "$(nproc)" "$@"

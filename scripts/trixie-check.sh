#!/usr/bin/env bash
# Builds and tests egowam against LibTorch 2.x on a machine that has only Debian 12's LibTorch
# 1.13: inside a Debian 13 (trixie) root made with debootstrap, whose archive carries LibTorch
# 2.6 (libtorch-dev 2.6.0), GCC 14, OpenCV 4.10, HDF5 1.14 and MuJoCo 2.2. Inside the root it
# runs the README's test command (scripts/test.sh: setup, build, the CI labels), then prints the
# compiler warnings of the build and the LibTorch it built against.
#
# Needs root (debootstrap, chroot, bind mounts) and Debian's archive. Not part of CI: a first
# run downloads ~1.5 GB and builds everything (~30 min on 2 cores); later runs are incremental.
#
#   scripts/trixie-check.sh [ctest arguments]
#   scripts/trixie-check.sh --run 'command'   # a command in the root, in /src (the checkout),
#                                             # after a first full run (the build is /build/egowam)
#
# EGOWAM_TRIXIE_ROOT   the root (default .trixie/ in the checkout, git-ignored)
# EGOWAM_TRIXIE_MIRROR Debian mirror (default http://deb.debian.org/debian)
# EGOWAM_CMAKE_ARGS    passed on to scripts/build.sh inside the root (e.g. -DEGOWAM_SUBSET=model)
# EGOWAM_CUDA_HOME     a CUDA toolkit with nccl.h (default /usr/local/cuda): where it is there, the
#                      NCCL code (src/train/process_group.cpp with EGOWAM_WITH_NCCL) is also
#                      compiled against trixie's LibTorch headers (-fsyntax-only: the CPU LibTorch
#                      has the headers, not the libraries)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
root="${EGOWAM_TRIXIE_ROOT:-$repo/.trixie}"
mirror="${EGOWAM_TRIXIE_MIRROR:-http://deb.debian.org/debian}"

[ "$(id -u)" -eq 0 ] || { echo "trixie-check: needs root (debootstrap, chroot, mount)" >&2; exit 1; }

if ! grep -qs '^VERSION_CODENAME=trixie$' "$root/etc/os-release"; then
  if [ -e "$root" ] && [ -n "$(ls -A "$root" 2>/dev/null)" ]; then
    echo "trixie-check: $root exists but is not a trixie root; remove it or set EGOWAM_TRIXIE_ROOT" >&2
    exit 1
  fi
  command -v debootstrap >/dev/null || DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap
  echo "trixie-check: debootstrap trixie into $root"
  partial="$root.partial-$$"
  rm -rf "$partial"
  debootstrap --variant=minbase trixie "$partial" "$mirror" >"$partial.log" 2>&1 ||
    { echo "trixie-check: debootstrap failed, see $partial.log" >&2; exit 1; }
  rm -rf "$root" && mv "$partial" "$root" && rm -f "$partial.log"
fi

mounted=()
cleanup() {
  local i
  for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do umount -l "${mounted[$i]}" 2>/dev/null || true; done
}
trap cleanup EXIT
bind() {  # bind <host path> <path inside the root>
  mkdir -p "$root$2"
  mountpoint -q "$root$2" || { mount --bind "$1" "$root$2"; mounted+=("$root$2"); }
}
mountpoint -q "$root/proc" || { mount -t proc proc "$root/proc"; mounted+=("$root/proc"); }
bind /dev /dev
bind /dev/pts /dev/pts
bind "$repo" /src
cp -L /etc/resolv.conf "$root/etc/resolv.conf"

in_root() {  # in_root [VAR=value ...] program [arguments]: in the root, with a clean environment
  chroot "$root" /usr/bin/env -i HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    LANG=C.UTF-8 DEBIAN_FRONTEND=noninteractive "$@"
}
if [ "${1:-}" = "--run" ]; then
  [ $# -eq 2 ] || { echo "trixie-check: --run takes one command" >&2; exit 1; }
  in_root /bin/bash -c "cd /src && $2"
  exit $?
fi

log="$root/build/trixie-check.log"
mkdir -p "$root/build"
echo "trixie-check: scripts/test.sh inside $root (log: $log)"
set +e
in_root EGOWAM_BUILD_DIR=/build/egowam EGOWAM_CMAKE_ARGS="${EGOWAM_CMAKE_ARGS:-}" \
  /bin/bash -c 'apt-get update -qq && cd /src && scripts/test.sh "$@"' trixie-check "$@" 2>&1 | tee "$log"
rc=${PIPESTATUS[0]}
set -e

nccl="not checked (no cuda_runtime_api.h and nccl.h under ${EGOWAM_CUDA_HOME:-/usr/local/cuda}/include)"
cuda_home="$(readlink -f "${EGOWAM_CUDA_HOME:-/usr/local/cuda}" || true)"
if [ -f "$cuda_home/include/cuda_runtime_api.h" ] && [ -f "$cuda_home/include/nccl.h" ]; then
  bind "$cuda_home" /opt/egowam-cuda
  # The one header a CUDA LibTorch build generates that the CPU package lacks.
  mkdir -p "$root/tmp/egowam-cuda-stub/c10/cuda/impl"
  echo '#define C10_CUDA_BUILD_SHARED_LIBS' >"$root/tmp/egowam-cuda-stub/c10/cuda/impl/cuda_cmake_macros.h"
  if in_root /usr/bin/c++ -std=gnu++17 -fsyntax-only -Wall -Wextra -Wno-unused-parameter -DUSE_DISTRIBUTED \
      -DEGOWAM_WITH_NCCL=1 -I/tmp/egowam-cuda-stub -I/opt/egowam-cuda/include -I/src/include -I/src/src \
      -isystem /usr/include/torch/csrc/api/include /src/src/train/process_group.cpp >"$root/build/nccl-check.log" 2>&1; then
    nccl="compiles ($(grep -c 'warning:' "$root/build/nccl-check.log" || true) warning(s)) against CUDA in $cuda_home"
  else
    nccl="FAILS to compile (see $root/build/nccl-check.log)"
    rc=1
  fi
fi

torch_version=$(in_root dpkg-query -W -f='${Version}' libtorch-dev 2>/dev/null || echo "not installed")
gcc_version=$(in_root gcc -dumpfullversion 2>/dev/null || echo "?")
warnings=$(grep -c 'warning:' "$log" || true)
echo "trixie-check: libtorch-dev $torch_version, gcc $gcc_version; $warnings compiler warning line(s) in this run's build"
{ grep 'warning:' "$log" || true; } | sed 's|^/src/||' | sort | uniq -c | sort -rn | head -20
echo "trixie-check: the NCCL code (process_group.cpp, EGOWAM_WITH_NCCL): $nccl"
echo "trixie-check: exit $rc"
exit "$rc"

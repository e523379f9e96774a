#!/usr/bin/env bash
# Builds and tests egowam against LibTorch 2.x on a machine that has only Debian 12's LibTorch
# 1.13: inside a Debian 13 (trixie) root made with debootstrap, whose archive carries LibTorch
# 2.6 (libtorch-dev 2.6.0), GCC 14, OpenCV 4.10, HDF5 1.14 and MuJoCo 2.2. Inside the root it
# runs the README's test command (scripts/test.sh: setup, build, the CI labels), then prints the
# compiler warnings of the build and the LibTorch it built against.
#
#   scripts/trixie-check.sh --suite forky [...]
#       the same against another Debian suite, in a root of its own (.forky/): forky (testing)
#       carried LibTorch 2.14.1, GCC 16, CMake 4.3, HDF5 2.2 and Mesa 26 without OSMesa on
#       2026-12-24. --suite comes first; --cuda is for trixie only (its package names).
#
# Needs root (debootstrap, chroot, bind mounts) and Debian's archive. Not part of CI: a first
# run downloads ~1.5 GB and builds everything (~30 min on 2 cores); later runs are incremental.
#
#   scripts/trixie-check.sh [ctest arguments]
#   scripts/trixie-check.sh --run 'command'   # a command in the root, in /src (the checkout),
#                                             # after a first full run (the build is /build/egowam)
#   scripts/trixie-check.sh --cuda [--run 'command']
#       builds everything against trixie's CUDA LibTorch 2.6 (contrib's libtorch-cuda-dev,
#       non-free's CUDA 12.4 and NCCL) in a root of its own (.trixie-cuda/, the build in
#       /build/egowam-cuda): CMake's CUDA path, ProcessGroupNCCL compiled and linked. cuDNN is not
#       installed (Debian's nvidia-cudnn fetches it from NVIDIA at install time), so LibTorch goes in
#       with dpkg --force-depends. With a cuDNN 9 on this machine (EGOWAM_CUDNN_DIR, or the lib/ or
#       lib64/ of EGOWAM_CUDA_HOME) the suite then runs there on the CPU, `cuda` label included;
#       without one, executables link with -Wl,--allow-shlib-undefined (egowam's own references
#       must still all resolve) and nothing runs. ~3 GB more to download.
#
# EGOWAM_TRIXIE_ROOT   the root (default .trixie/ in the checkout, or .trixie-cuda/; git-ignored)
# EGOWAM_TRIXIE_MIRROR Debian mirror (default http://deb.debian.org/debian)
# EGOWAM_CMAKE_ARGS    passed on to scripts/build.sh inside the root (e.g. -DEGOWAM_SUBSET=model)
# EGOWAM_CUDNN_DIR     --cuda: a folder with libcudnn.so.9 (default: looked for in EGOWAM_CUDA_HOME)
# EGOWAM_CUDA_HOME     a CUDA toolkit with nccl.h (default /usr/local/cuda): where it is there, the
#                      NCCL code (src/train/process_group.cpp with EGOWAM_WITH_NCCL) is also
#                      compiled against trixie's LibTorch headers (-fsyntax-only: the CPU LibTorch
#                      has the headers, not the libraries)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
suite=trixie
if [ "${1:-}" = "--suite" ]; then
  [ -n "${2:-}" ] || { echo "trixie-check: --suite needs a Debian suite (forky, sid)" >&2; exit 1; }
  suite="$2"; shift 2
fi
cuda=0
if [ "${1:-}" = "--cuda" ]; then cuda=1; shift; fi
[ "$cuda" = 0 ] || [ "$suite" = trixie ] || { echo "trixie-check: --cuda is for trixie only" >&2; exit 1; }
if [ "$cuda" = 1 ]; then root="${EGOWAM_TRIXIE_ROOT:-$repo/.trixie-cuda}"; else root="${EGOWAM_TRIXIE_ROOT:-$repo/.$suite}"; fi
mirror="${EGOWAM_TRIXIE_MIRROR:-http://deb.debian.org/debian}"

[ "$(id -u)" -eq 0 ] || { echo "trixie-check: needs root (debootstrap, chroot, mount)" >&2; exit 1; }

codename="$suite"
[ "$suite" = sid ] && codename=forky  # sid's os-release names the next release
if ! grep -qs "^VERSION_CODENAME=$codename\$" "$root/etc/os-release"; then
  if [ -e "$root" ] && [ -n "$(ls -A "$root" 2>/dev/null)" ]; then
    echo "trixie-check: $root exists but is not a $suite root; remove it or set EGOWAM_TRIXIE_ROOT" >&2
    exit 1
  fi
  command -v debootstrap >/dev/null || DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap
  echo "trixie-check: debootstrap $suite into $root"
  partial="$root.partial-$$"
  rm -rf "$partial"
  script=/usr/share/debootstrap/scripts/$suite
  [ -e "$script" ] || script=/usr/share/debootstrap/scripts/sid  # an older debootstrap's name for what follows
  debootstrap --variant=minbase "$suite" "$partial" "$mirror" "$script" >"$partial.log" 2>&1 ||
    { echo "trixie-check: debootstrap failed, see $partial.log" >&2; exit 1; }
  rm -rf "$root" && mv "$partial" "$root" && rm -f "$partial.log"
fi

# A testing or unstable suite's Release file expires within days; the mirror may serve one older
# than that (forky's had expired 48 days before 2026-12-24 here), which apt then refuses.
if [ "$suite" != trixie ]; then
  echo 'Acquire::Check-Valid-Until "false";' >"$root/etc/apt/apt.conf.d/99egowam-valid-until"
fi
# CUDA LibTorch is in contrib, CUDA and NCCL in non-free.
if [ "$cuda" = 1 ]; then echo "deb $mirror trixie main contrib non-free" >"$root/etc/apt/sources.list"; fi

cuda_home="$(readlink -f "${EGOWAM_CUDA_HOME:-/usr/local/cuda}" || true)"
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

if [ "$cuda" = 1 ]; then
  log="$root/build/trixie-cuda-check.log"
  mkdir -p "$root/build"
  # cuDNN: trixie's nvidia-cudnn fetches it from NVIDIA at install time, so it is not installed.
  # Where this machine has a cuDNN 9 (EGOWAM_CUDNN_DIR, or the CUDA toolkit's lib/ or lib64/),
  # executables link against it and run (on the CPU: the `cuda` tests skip without a GPU);
  # else they link with -Wl,--allow-shlib-undefined and nothing is run.
  cudnn_dir="${EGOWAM_CUDNN_DIR:-}"
  if [ -z "$cudnn_dir" ]; then
    for d in "$cuda_home/lib" "$cuda_home/lib64"; do [ -f "$d/libcudnn.so.9" ] && { cudnn_dir="$d"; break; }; done
  fi
  if [ -n "$cudnn_dir" ]; then
    [ -f "$cudnn_dir/libcudnn.so.9" ] || { echo "trixie-check: EGOWAM_CUDNN_DIR=$cudnn_dir has no libcudnn.so.9" >&2; exit 1; }
    # Only cuDNN's loader library: the toolkit beside it may be another CUDA than trixie's 12.4.
    mkdir -p "$root/opt/egowam-cudnn"
    rm -f "$root"/opt/egowam-cudnn/libcudnn*
    cp -P "$cudnn_dir"/libcudnn.so* "$root/opt/egowam-cudnn/"  # the loader; it opens the rest on use
    link_args="-DCMAKE_EXE_LINKER_FLAGS=-Wl,-rpath-link,/opt/egowam-cudnn"
    library_path=/opt/egowam-cudnn
    test_labels='^(unit|integration|cuda)$'
  else
    # --no-as-needed: trixie's GCC links --as-needed, and with --allow-shlib-undefined that left
    # libblas's sgemm_ undefined for model/attention.cpp.
    link_args="-DCMAKE_EXE_LINKER_FLAGS=-Wl,--no-as-needed,--allow-shlib-undefined"
    link_args="$link_args -DCMAKE_GTEST_DISCOVER_TESTS_DISCOVERY_MODE=PRE_TEST"  # nothing runs at build time
    library_path=""
    test_labels=""
  fi
  echo "trixie-check: build against trixie's CUDA LibTorch inside $root (log: $log)"
  echo "trixie-check: cuDNN: ${cudnn_dir:-none (build only)}"
  set +e
  in_root EGOWAM_CMAKE_ARGS="${EGOWAM_CMAKE_ARGS:-}" LINK_ARGS="$link_args" LD_LIBRARY_PATH="$library_path" \
    TEST_LABELS="$test_labels" /bin/bash -euo pipefail -c '
    apt-get update -qq
    if ! dpkg-query -W -f="\${Status}" libtorch-cuda-dev 2>/dev/null | grep -q "install ok installed"; then
      (cd /src && scripts/setup.sh)  # the rest of what egowam needs, with the CPU LibTorch ...
      apt-get remove -y -qq libtorch-dev libtorch2.6  # ... which conflicts with the CUDA one
      apt-get install -y -qq nvidia-cuda-toolkit libnccl-dev libnccl2 libcuda1 libcudart12 libcublas12 \
        libcublaslt12 libcufft11 libcurand10 libcusolver11 libcusparse12 libnvrtc12 libnvtoolsext1 \
        libgloo-cuda-0 libgloo-cuda-dev libtensorpipe-cuda-0 python3-dev libprotobuf-dev
      cd /tmp && apt-get download -qq libtorch-cuda-2.6 libtorch-cuda-dev
      dpkg -i --force-depends libtorch-cuda-2.6_*.deb libtorch-cuda-dev_*.deb  # all but nvidia-cudnn
      rm -f libtorch-cuda-2.6_*.deb libtorch-cuda-dev_*.deb
    fi
    [ -z "$LD_LIBRARY_PATH" ] && unset LD_LIBRARY_PATH
    cmake -S /src -B /build/egowam-cuda -G Ninja $LINK_ARGS $EGOWAM_CMAKE_ARGS
    ninja -C /build/egowam-cuda -j "$(nproc)"
    if [ -n "$TEST_LABELS" ]; then
      cd /build/egowam-cuda && ctest -L "$TEST_LABELS" -j "$(nproc)" --output-on-failure --timeout 1500
    fi
  ' 2>&1 | tee "$log"
  rc=${PIPESTATUS[0]}
  set -e
  torch_version=$(in_root dpkg-query -W -f='${Version}' libtorch-cuda-dev 2>/dev/null || echo "not installed")
  nccl_refs=0
  if [ -x "$root/build/egowam-cuda/bin/egowam" ]; then
    nccl_refs=$(in_root nm -C --undefined-only /build/egowam-cuda/bin/egowam | grep -c 'ProcessGroupNCCL::' || true)
  fi
  echo "trixie-check: libtorch-cuda-dev $torch_version, $(grep -c 'warning:' "$log" || true) compiler warning line(s) in this run's build"
  { grep 'warning:' "$log" || true; } | sed 's|^/src/||' | sort | uniq -c | sort -rn | head -20
  grep -E 'egowam: (LibTorch|ProcessGroupNCCL)' "$log" || true
  echo "trixie-check: bin/egowam references $nccl_refs ProcessGroupNCCL function(s) of libtorch_cuda"
  grep -E '^[0-9]+% tests passed' "$log" || echo "trixie-check: no tests run"
  echo "trixie-check: exit $rc"
  exit "$rc"
fi

log="$root/build/$suite-check.log"
mkdir -p "$root/build"
echo "trixie-check: scripts/test.sh inside the $suite root $root (log: $log)"
set +e
in_root EGOWAM_BUILD_DIR=/build/egowam EGOWAM_CMAKE_ARGS="${EGOWAM_CMAKE_ARGS:-}" \
  /bin/bash -c 'apt-get update -qq && cd /src && scripts/test.sh "$@"' trixie-check "$@" 2>&1 | tee "$log"
rc=${PIPESTATUS[0]}
set -e

torch_version=$(in_root dpkg-query -W -f='${Version}' libtorch-dev 2>/dev/null || echo "not installed")
nccl="not checked (no cuda_runtime_api.h and nccl.h under ${EGOWAM_CUDA_HOME:-/usr/local/cuda}/include)"
if [ -f "$cuda_home/include/cuda_runtime_api.h" ] && [ -f "$cuda_home/include/nccl.h" ]; then
  bind "$cuda_home" /opt/egowam-cuda
  # The one header a CUDA LibTorch build generates that the CPU package lacks.
  mkdir -p "$root/tmp/egowam-cuda-stub/c10/cuda/impl"
  echo '#define C10_CUDA_BUILD_SHARED_LIBS' >"$root/tmp/egowam-cuda-stub/c10/cuda/impl/cuda_cmake_macros.h"
  # The standard CMake picks (CMakeLists.txt): C++20 against a LibTorch of 2.12 on, else C++17.
  std=gnu++17
  in_root dpkg --compare-versions "$torch_version" ge 2.12 2>/dev/null && std=gnu++20
  if in_root /usr/bin/c++ -std=$std -fsyntax-only -Wall -Wextra -Wno-unused-parameter -DUSE_DISTRIBUTED \
      -DEGOWAM_WITH_NCCL=1 -I/tmp/egowam-cuda-stub -I/opt/egowam-cuda/include -I/src/include -I/src/src \
      -isystem /usr/include/torch/csrc/api/include /src/src/train/process_group.cpp >"$root/build/nccl-check.log" 2>&1; then
    nccl="compiles ($(grep -c 'warning:' "$root/build/nccl-check.log" || true) warning(s)) against CUDA in $cuda_home"
  else
    nccl="FAILS to compile (see $root/build/nccl-check.log)"
    rc=1
  fi
fi

gcc_version=$(in_root gcc -dumpfullversion 2>/dev/null || echo "?")
warnings=$(grep -c 'warning:' "$log" || true)
echo "trixie-check: libtorch-dev $torch_version, gcc $gcc_version; $warnings compiler warning line(s) in this run's build"
{ grep 'warning:' "$log" || true; } | sed 's|^/src/||' | sort | uniq -c | sort -rn | head -20
echo "trixie-check: the NCCL code (process_group.cpp, EGOWAM_WITH_NCCL): $nccl"
echo "trixie-check: exit $rc"
exit "$rc"

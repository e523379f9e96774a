#!/usr/bin/env bash
# Installs every Debian package egowam needs. Idempotent: packages already present are skipped.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libtorch-dev libopenblas0-openmp libblas-dev
  libhdf5-dev
  libmujoco-dev libqhull-dev libegl-dev libegl1 libegl-mesa0
  libgloo-dev
  libopencv-dev
  libyaml-cpp-dev nlohmann-json3-dev libcli11-dev
  zlib1g-dev libzip-dev libeigen3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  gnuplot-nox
  python3-torch python3-numpy
  libzstd-dev python3-numcodecs python3-zstandard python3-crc32c python3-pil
  libboost-dev python3-websockets python3-msgpack
  libsnappy-dev libavformat-dev libavcodec-dev libswscale-dev libavutil-dev ffmpeg
  slurm-wlm munge
)
# The simulator renders through OSMesa where Mesa still has it (Debian 12; Mesa 25.1 removed it),
# else through EGL (src/sim/gl_context.h): libosmesa6 where the archive carries it (asked again
# after apt-get update below, for a machine whose package lists are empty).
osmesa_in_archive() { apt-cache show libosmesa6 >/dev/null 2>&1; }
if osmesa_in_archive; then packages+=(libosmesa6); fi
# Node.js runs the independent Parquet implementations the io tests compare against
# (tests/io/parquet/js); Debian's packages unless a Node.js with npm is already installed.
if ! command -v npm >/dev/null 2>&1; then packages+=(nodejs npm); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

install_node_modules() {
  # The npm packages of tests/io/parquet/js, pinned by its package-lock.json.
  local dir
  dir="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/tests/io/parquet/js"
  if [ ! -d "$dir/node_modules" ] || [ "$dir/package-lock.json" -nt "$dir/node_modules" ]; then
    echo "setup: npm ci in tests/io/parquet/js"
    (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error && touch node_modules)
  fi
}

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
  install_node_modules
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "setup: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  SUDO="sudo"
fi

echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
if [[ " ${packages[*]} " != *" libosmesa6 "* ]] && osmesa_in_archive; then missing+=(libosmesa6); fi
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"

# Debian's LibTorch must pick OpenBLAS (OpenMP build), not reference BLAS: ~15x faster.
for alt in libblas.so.3-x86_64-linux-gnu liblapack.so.3-x86_64-linux-gnu; do
  target=$(update-alternatives --list "$alt" 2>/dev/null | grep openblas-openmp | head -1 || true)
  if [ -n "$target" ]; then $SUDO update-alternatives --set "$alt" "$target" >/dev/null; fi
done
install_node_modules
echo "setup: done"

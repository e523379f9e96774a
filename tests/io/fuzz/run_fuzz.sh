#!/usr/bin/env bash
# Bounded libFuzzer runs over the file readers (maintenance, not CI): npy/npz, safetensors,
# the YAML config loader, the dataset manifest, the normaliser stats, Zarr v3 arrays and Parquet files.
#   tests/io/fuzz/run_fuzz.sh [seconds per target, default 60] [build dir, default build-fuzz]
# Environment: FUZZ_TARGETS (default "npy st config manifest stats zarr parquet") picks targets;
# FUZZ_ARGS adds libFuzzer flags (e.g. -runs=1000000); ASAN_OPTIONS replaces detect_leaks=1
# (detect_leaks=1:malloc_context_size=2 runs the config target about 4x faster); FUZZ_SEED_DATASET names a dataset folder
# (manifest.json, stats.json, episodes/) to seed the manifest/stats corpora and episodes with
# (default: the checked-in seeds under tests/io/fuzz/seeds/ only).
# Needs clang++ (Debian clang-14) with libFuzzer, and the project's system libraries (yaml-cpp,
# HDF5, Eigen, nlohmann-json, libzip, LibTorch for safetensors); prints executions and crashes
# per target. Crash inputs are $out/crash_<target>_*; tests/io/fuzz/regressions/<target>/ holds
# the inputs of findings, each run once before fuzzing: one that still fails is a finding not
# fixed yet (bench/RESULTS.md lists them), and marks the target failed.
set -euo pipefail
secs=${1:-60}
out=${2:-build-fuzz}
targets=${FUZZ_TARGETS:-npy st config manifest stats zarr parquet}
root=$(cd "$(dirname "$0")/../../.." && pwd)
here=$root/tests/io/fuzz
CXX=${CXX:-clang++}
command -v "$CXX" >/dev/null || { echo "run_fuzz: $CXX not found; install clang to fuzz" >&2; exit 1; }
mkdir -p "$out" "$out/obj"
out=$(cd "$out" && pwd)
flags=(-std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -I"$root/include")
torch_inc=(-isystem /usr/include/torch/csrc/api/include)
# The config/manifest/stats targets compile the library sources they reach into objects of
# their own (instrumented for coverage, ASan and UBSan); UBSan stops at its first report there
# (-fno-sanitize-recover), so undefined behaviour counts as a crash. HDF5, yaml-cpp and the
# standard library are the system's, not instrumented.
lib_flags=(-std=c++17 -O1 -g -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
  -DEGOWAM_SOURCE_DIR="\"$root\"" -DEGOWAM_VERSION="\"fuzz\"" -I"$root/include" -isystem /usr/include/eigen3
  -isystem /usr/include/hdf5/serial)
link_flags=(-fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
hdf5_libs=(-L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5_cpp -lhdf5)
want() { [[ " $targets " == *" $1 "* ]]; }
objects() {  # compiles the named sources (relative to the root) into $out/obj, prints the objects
  local src obj
  for src in "$@"; do
    obj=$out/obj/$(echo "$src" | tr / _).o
    if [ ! -f "$obj" ] || [ "$root/$src" -nt "$obj" ] || [ -n "$(find "$root/include" -newer "$obj" -name '*.h' | head -1)" ]; then
      "$CXX" "${lib_flags[@]}" -c "$root/$src" -o "$obj" >&2
    fi
    echo "$obj"
  done
}
archive() {  # archive NAME OBJECTS...: a static library, so the link takes only the objects it needs
  local lib=$out/obj/lib$1.a
  shift
  rm -f "$lib"
  ar rcs "$lib" "$@"
  echo "$lib"
}
echo "building fuzzers in $out (commit $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo '?'))"
# The npz container goes through the system libzip, which is not instrumented: its huge
# allocations and segfaults are still caught, but not its out-of-bounds reads, and its
# branches do not guide the fuzzer.
io_src=("$root/src/io/npy.cpp" "$root/src/io/npz.cpp" "$root/src/io/binary_file.cpp" "$root/src/core/fs.cpp")
if want npy; then
  "$CXX" "${flags[@]}" "$here/fuzz_npy.cpp" "${io_src[@]}" -lzip -o "$out/fuzz_npy"
fi
if want st; then
  "$CXX" "${flags[@]}" "${torch_inc[@]}" "$here/fuzz_safetensors.cpp" "$root/src/io/safetensors.cpp" \
    "${io_src[@]}" -lzip -ltorch -ltorch_cpu -lc10 -o "$out/fuzz_safetensors"
fi
# The plain (not LibTorch) sources of an area's libraries as src/<area>/sources.cmake lists
# them, without the importers (src/io/import/) and without the files that need OpenCV (none of
# the readers fuzzed here does), so that a file an area gains is linked without editing this.
area_sources() {
  local src
  # Only the libraries declared without TORCH (egowam_core, not egowam_core_torch).
  for src in $(awk '/^egowam_library\(/ { torch = ($0 ~ / TORCH/) } !torch' "$root/src/$1/sources.cmake" |
               grep -Eo "src/$1/[A-Za-z0-9_]+\.cpp" | sort -u); do
    grep -q '<opencv2/' "$root/$src" && continue
    echo "$src"
  done
}
mapfile -t core_src < <(area_sources core)
if want config; then
  mapfile -t objs < <(objects "${core_src[@]}")
  "$CXX" "${lib_flags[@]}" -c "$here/fuzz_config.cpp" -o "$out/obj/fuzz_config.o"
  "$CXX" "${link_flags[@]}" "$out/obj/fuzz_config.o" "$(archive config "${objs[@]}")" -lyaml-cpp -pthread -o "$out/fuzz_config"
fi
# The Zarr v3 reader (EgoVerse episodes) with the core sources it reaches.
if want zarr; then
  mapfile -t objs < <(objects "${core_src[@]}" src/io/zarr.cpp src/io/binary_file.cpp)
  "$CXX" "${lib_flags[@]}" -c "$here/fuzz_zarr.cpp" -o "$out/obj/fuzz_zarr.o"
  "$CXX" "${link_flags[@]}" "$out/obj/fuzz_zarr.o" "$(archive zarr "${objs[@]}")" -lyaml-cpp -lzstd -pthread -o "$out/fuzz_zarr"
fi
# The Parquet reader (LeRobot tables) with the core sources and the zstd helpers it reaches.
if want parquet; then
  mapfile -t objs < <(objects "${core_src[@]}" src/io/zarr.cpp src/io/binary_file.cpp src/io/parquet/thrift.cpp \
    src/io/parquet/encoding.cpp src/io/parquet/reader.cpp src/io/parquet/writer.cpp)
  "$CXX" "${lib_flags[@]}" -c "$here/fuzz_parquet.cpp" -o "$out/obj/fuzz_parquet.o"
  "$CXX" "${link_flags[@]}" "$out/obj/fuzz_parquet.o" "$(archive parquet "${objs[@]}")" -lyaml-cpp -lzstd -lsnappy -lz -pthread -o "$out/fuzz_parquet"
fi
# Dataset::open lives beside DatasetWriter (episode files through HDF5), and the stats reader
# beside `egowam stats` (episodes, chunks, quantiles, geometry): the areas below link whole.
mapfile -t geometry_src < <(area_sources geometry)
mapfile -t io_plain_src < <(area_sources io)
mapfile -t data_plain_src < <(area_sources data)
data_src=("${core_src[@]}" "${geometry_src[@]}" "${io_plain_src[@]}")
if want manifest; then
  mapfile -t objs < <(objects "${data_src[@]}")
  "$CXX" "${lib_flags[@]}" -c "$here/fuzz_manifest.cpp" -o "$out/obj/fuzz_manifest.o"
  "$CXX" "${link_flags[@]}" "$out/obj/fuzz_manifest.o" "$(archive manifest "${objs[@]}")" -lyaml-cpp "${hdf5_libs[@]}" -lzip -lz -lzstd -pthread -o "$out/fuzz_manifest"
fi
if want stats; then
  mapfile -t objs < <(objects "${data_src[@]}" "${data_plain_src[@]}")
  "$CXX" "${lib_flags[@]}" -c "$here/fuzz_stats.cpp" -o "$out/obj/fuzz_stats.o"
  "$CXX" "${link_flags[@]}" "$out/obj/fuzz_stats.o" "$(archive stats "${objs[@]}")" -lyaml-cpp "${hdf5_libs[@]}" -lzip -lz -lzstd -pthread -o "$out/fuzz_stats"
fi

# Seed corpora: small valid files.
mkdir -p "$out/corpus_npy" "$out/corpus_st" "$out/corpus_config" "$out/corpus_manifest" "$out/corpus_stats" "$out/corpus_zarr" \
  "$out/corpus_parquet"
python3 - "$out" <<'PY' || true
import json, struct, sys, zipfile, io
out = sys.argv[1]
hdr = "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2), }"
hdr += " " * ((64 - (10 + len(hdr) + 1) % 64) % 64) + "\n"
npy = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(hdr)) + hdr.encode() + b"\x00" * 16
open(f"{out}/corpus_npy/a.npy", "wb").write(npy)
buf = io.BytesIO()
with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
    z.writestr("x.npy", npy)
open(f"{out}/corpus_npy/b.npz", "wb").write(buf.getvalue())
# Stored, two members, one with NumPy's zip64 local header (np.savez uses force_zip64).
buf = io.BytesIO()
with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
    z.writestr("x.npy", npy)
    with z.open("y.npy", "w", force_zip64=True) as f:
        f.write(npy)
open(f"{out}/corpus_npy/c.npz", "wb").write(buf.getvalue())
h = json.dumps({"w": {"dtype": "F32", "shape": [2, 2], "data_offsets": [0, 16]}, "__metadata__": {"a": "b"}}).encode()
open(f"{out}/corpus_st/a.safetensors", "wb").write(struct.pack("<Q", len(h)) + h + b"\x00" * 16)
PY
# Config seeds: every preset of the repository as the YAML part under an override line, its
# `defaults:` pointed at the fuzzer's tiny presets (tests/io/fuzz/seeds/presets, the fuzzer's
# EGOWAM_CONFIG_DIR: parsing the full preset chain costs ~40 ms an execution under ASan), and
# files naming each other, a preset chain and a cycle in `defaults:`.
i=0
while IFS= read -r -d '' f; do
  { echo "train.steps=3"; sed 's/^defaults:.*/defaults: [base]/' "$f"; } >"$out/corpus_config/preset_$i.yaml"
  i=$((i + 1))
done < <(find "$root/configs" -name '*.yaml' -print0 | sort -z)
printf 'model.trunk.width=[1, 2]\ndefaults: [b.cfg]\ntrain: {steps: 5, lr: 1.0e-3}\n%%%%\ntrain: {steps: 2, batch: {robot: 4}}\nseed: 1\n' \
  >"$out/corpus_config/pair.yaml"
printf 'data.chunk_k=4\ndefaults: [chain, base]\ntrain: {steps: 5}\n' >"$out/corpus_config/chain.yaml"
printf 'seed=1\ndefaults: [loop]\n' >"$out/corpus_config/loop.yaml"
printf 'train.lrr=1\ndefaults: [a.cfg]\nmodle: {trunk: 1}\n' >"$out/corpus_config/cycle_typo.yaml"
cp "$here"/seeds/manifest/* "$out/corpus_manifest/" 2>/dev/null || true
cp "$here"/seeds/stats/* "$out/corpus_stats/" 2>/dev/null || true
cp "$here"/seeds/zarr/* "$out/corpus_zarr/" 2>/dev/null || true
# Parquet seeds: the arrow-rs fixtures of tests/io/parquet (v1/v2 pages, every codec and encoding).
cp "$root"/tests/io/parquet/fixtures/*.parquet "$out/corpus_parquet/" 2>/dev/null || true
if [ -n "${FUZZ_SEED_DATASET:-}" ]; then
  cp "$FUZZ_SEED_DATASET/manifest.json" "$out/corpus_manifest/dataset_manifest.json" 2>/dev/null || true
  cp "$FUZZ_SEED_DATASET/stats.json" "$out/corpus_stats/dataset_stats.json" 2>/dev/null || true
fi

total_crashes=0
failed=0
for target in $targets; do
  case $target in
    st) bin=$out/fuzz_safetensors ;;
    *) bin=$out/fuzz_$target ;;
  esac
  max_len=4096
  [ "$target" = parquet ] && max_len=32768  # the seed files are 8-25 KB
  log=$out/fuzz_$target.log
  # Past findings first: each must now run clean (a regression fails the target).
  regress=()
  [ -d "$here/regressions/$target" ] && mapfile -t regress < <(find "$here/regressions/$target" -type f | sort)
  rc=0
  if [ ${#regress[@]} -gt 0 ]; then
    set +e
    FUZZ_CONFIG_PRESETS="$here/seeds/presets" FUZZ_MANIFEST_EPISODES="${FUZZ_SEED_DATASET:-}" \
      "$bin" "${regress[@]}" >"$out/fuzz_${target}_regressions.log" 2>&1
    rc=$?
    set -e
    [ $rc -ne 0 ] && echo "fuzz $target: a regression input fails (log $out/fuzz_${target}_regressions.log)"
  fi
  # Artifacts of an earlier run move aside, so the count below is this run's.
  mkdir -p "$out/previous"
  find "$out" -maxdepth 1 -name "crash_${target}_*" -exec mv -t "$out/previous" {} +
  start=$(date +%s)
  set +e
  # shellcheck disable=SC2086  # FUZZ_ARGS is a list of flags
  FUZZ_CONFIG_PRESETS="$here/seeds/presets" FUZZ_MANIFEST_EPISODES="${FUZZ_SEED_DATASET:-}" \
    ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}" UBSAN_OPTIONS=print_stacktrace=1 \
    "$bin" "$out/corpus_$target" -max_total_time="$secs" -max_len="$max_len" -print_final_stats=1 ${FUZZ_ARGS:-} \
    -artifact_prefix="$out/crash_${target}_" >"$log" 2>&1
  frc=$?
  set -e
  [ $rc -eq 0 ] && rc=$frc
  took=$(($(date +%s) - start))
  execs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -Eo '[0-9]+$' || true)
  [ -z "$execs" ] && execs=$(grep -Eo '#[0-9]+' "$log" | tail -1 | tr -d '#')
  # libFuzzer's slow-unit reports are inputs that took over 10 s (a starved fuzzer writes them
  # too): listed apart, replay them to tell; every other artifact is a crash, leak, timeout or OOM.
  crashes=$(find "$out" -maxdepth 1 -name "crash_${target}_*" ! -name "crash_${target}_slow-unit-*" | wc -l)
  slow=$(find "$out" -maxdepth 1 -name "crash_${target}_slow-unit-*" | wc -l)  # (ls would fail under pipefail)
  ubsan=$(grep -c 'runtime error:' "$log" || true)
  total_crashes=$((total_crashes + crashes))
  [ "$rc" -ne 0 ] && failed=1
  echo "fuzz $target: ${took}s, executions ${execs:-?}, crashes $crashes, slow units $slow, UBSan reports $ubsan, exit $rc (log $log)"
done
[ "$total_crashes" -eq 0 ] && [ "$failed" -eq 0 ]

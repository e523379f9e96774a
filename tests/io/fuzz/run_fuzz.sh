#!/usr/bin/env bash
# Bounded libFuzzer runs over the npy/npz and safetensors readers (maintenance, not CI).
#   tests/io/fuzz/run_fuzz.sh [seconds per target, default 60] [build dir, default build-fuzz]
# Needs clang++ (Debian clang-14) with libFuzzer; prints executions and crashes per target.
set -euo pipefail
secs=${1:-60}
out=${2:-build-fuzz}
root=$(cd "$(dirname "$0")/../../.." && pwd)
CXX=${CXX:-clang++}
command -v "$CXX" >/dev/null || { echo "run_fuzz: $CXX not found; install clang to fuzz" >&2; exit 1; }
mkdir -p "$out"
flags=(-std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -I"$root/include")
torch_inc=(-isystem /usr/include/torch/csrc/api/include)
echo "building fuzzers in $out"
# The npz container goes through the system libzip, which is not instrumented: its huge
# allocations and segfaults are still caught, but not its out-of-bounds reads, and its
# branches do not guide the fuzzer.
io_src=("$root/src/io/npy.cpp" "$root/src/io/npz.cpp" "$root/src/io/binary_file.cpp" "$root/src/core/fs.cpp")
"$CXX" "${flags[@]}" "$root/tests/io/fuzz/fuzz_npy.cpp" "${io_src[@]}" -lzip -o "$out/fuzz_npy"
"$CXX" "${flags[@]}" "${torch_inc[@]}" "$root/tests/io/fuzz/fuzz_safetensors.cpp" "$root/src/io/safetensors.cpp" \
  "${io_src[@]}" -lzip -ltorch -ltorch_cpu -lc10 -o "$out/fuzz_safetensors"
# Seed corpora: small valid files.
mkdir -p "$out/corpus_npy" "$out/corpus_st"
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
for target in npy st; do
  bin=$out/fuzz_npy; [ $target = st ] && bin=$out/fuzz_safetensors
  log=$out/fuzz_$target.log
  set +e
  ASAN_OPTIONS=detect_leaks=1 "$bin" "$out/corpus_$target" -max_total_time="$secs" -max_len=4096 \
    -artifact_prefix="$out/crash_${target}_" >"$log" 2>&1
  rc=$?
  set -e
  execs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -Eo '[0-9]+$' || true)
  [ -z "$execs" ] && execs=$(grep -Eo '#[0-9]+' "$log" | tail -1 | tr -d '#')
  crashes=$(find "$out" -maxdepth 1 -name "crash_${target}_*" | wc -l)  # (ls would fail under pipefail)
  echo "fuzz $target: ${secs}s, executions ${execs:-?}, crashes $crashes, exit $rc (log $log)"
done

#!/usr/bin/env bash
# Fault injection (maintenance, not CI): kill -9 at random points of collect / prepare /
# train / study, rerun, and check the outputs against an uninterrupted reference run.
#   scripts/fault-inject.sh [rounds, default 20] [egowam binary, default build/bin/egowam]
#                           [work dir, default /tmp/egowam-fault-inject]
# Environment: FI_SEED (random seed of the kill delays, default 1), FI_STAGES (default
# "collect prepare train study"; rounds go round-robin over them), FI_NICE (default 10),
# FI_TRAIN_STEPS / FI_CHECKPOINT_EVERY (the train stage's steps and checkpoint period, default
# 8 / 2: more steps put more kills between checkpoints, so more rounds resume mid-run).
#
# Setup: the binary and configs/ are copied into the work dir (a rebuild does not change them
# mid-run), then every stage runs once uninterrupted as its reference, timed. Each round then
# runs one stage again in the same folder (<work>/cur/<stage>, so embedded paths agree with
# the reference), sends SIGKILL to its process group after a delay uniform in
# [0.2 s, reference duration], and checks
#   (a) after the kill: no complete-looking partial output. Every file under a final name
#       (no `.tmp-` component) must be one the reference has, and read back: JSON parses;
#       episode and cache files (HDF5) have the reference's size and differ from it only in
#       HDF5's object timestamps (<= 256 bytes), episodes also `egowam inspect` like the
#       reference's; a dataset folder with manifest.json inspects; a checkpoint folder
#       step_N has every file of the reference's step_N, weights and trainer state
#       byte-identical, optimizer.pt a sound zip holding the same tensor records (its bytes
#       differ between two uninterrupted runs: LibTorch keys optimiser state by tensor
#       address); `latest` names a complete checkpoint;
#   (b) the rerun (the same command; collect adds --overwrite when the folder already holds a
#       dataset; train resumes with `train --resume RUN` when RUN/config.yaml is there, else
#       reruns the same command) exits 0;
#   (c) after the rerun: the same file list as the reference (temporaries aside), the same
#       contents as in (a) for every file, so a resumed training's final checkpoint is
#       byte-identical to the uninterrupted one (sha256 printed), and JSON records equal
#       but for their wall-clock keys (seconds, created). metrics.csv (timing columns aside)
#       and leftover temporaries are reported as warnings, not failures.
# Each round logs stage, delay and outcome; a failing round keeps its folder, as the kill
# left it and after the rerun, under <work>/failed/. The last line is
# `fault-inject: N rounds, K failures`; the exit code is 1 when K > 0.
set -uo pipefail
rounds=${1:-20}
root=$(cd "$(dirname "$0")/.." && pwd)
bin_in=${2:-$root/build/bin/egowam}
work=${3:-/tmp/egowam-fault-inject}
seed=${FI_SEED:-1}
stages=(${FI_STAGES:-collect prepare train study})
nice_level=${FI_NICE:-10}
train_steps=${FI_TRAIN_STEPS:-8}
checkpoint_every=${FI_CHECKPOINT_EVERY:-2}
[ -x "$bin_in" ] || { echo "fault-inject: $bin_in is not an executable egowam binary" >&2; exit 2; }
command -v setsid >/dev/null || { echo "fault-inject: needs setsid (util-linux)" >&2; exit 2; }
py=/usr/bin/python3
[ -x "$py" ] || py=python3

rm -rf "$work"
mkdir -p "$work/ref" "$work/cur" "$work/failed" "$work/data" "$work/logs"
cp "$bin_in" "$work/egowam"
cp -r "$root/configs" "$work/configs"
export EGOWAM_CONFIG_DIR=$work/configs
bin=$work/egowam
start_all=$(date +%s)
echo "fault-inject: binary $bin_in ($(stat -c '%y' "$bin_in" | cut -d. -f1), sha256 $(sha256sum "$bin_in" | cut -c1-12)), tree $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo '?'), work $work, $rounds rounds, seed $seed"

# --- the stages' commands: stage_cmd STAGE DIR (DIR is the stage's output folder) -----------
E=("$bin" --threads 1 -q)
stage_cmd() {
  local dir=$2
  case $1 in
    collect) cmd=("${E[@]}" collect --episodes 2 --workers 1 --tracks 16 --image-size 64 --seed 0 --out "$dir") ;;
    prepare) cmd=("${E[@]}" prepare "$dir" --targets flow3d --preset smoke) ;;
    train) cmd=("${E[@]}" train smoke "train.data.robot=$work/data/robot" "train.data.human=$work/data/human"
      "train.steps=$train_steps" "train.checkpoint_every=$checkpoint_every" train.keep_checkpoints=100 --out "$dir") ;;
    study) cmd=("${E[@]}" study --preset smoke --arms bc_robot --out "$dir" 'study.splits=[id]' train.steps=4
      train.checkpoint_every=2 study.eval_episodes=1 study.eval_videos=0) ;;
  esac
}
# The command a user reruns after a kill.
rerun_cmd() {
  local dir=$2
  stage_cmd "$1" "$dir"
  rerun_what="the same command"
  case $1 in
    collect) [ -f "$dir/manifest.json" ] && cmd+=(--overwrite) && rerun_what="the same command + --overwrite" ;;
    train) [ -f "$dir/config.yaml" ] && cmd=("${E[@]}" train --resume "$dir") && rerun_what="train --resume" ;;
  esac
  return 0
}
# What a stage starts from (prepare works on a copy of a collected dataset).
stage_input() {
  rm -rf "$work/cur/$1"
  [ "$1" = prepare ] && cp -a "$work/data/robot" "$work/cur/prepare"
  return 0
}

# --- the checker -------------------------------------------------------------------------
cat >"$work/fi_check.py" <<'PY'
"""fi_check.py MODE ROUND_DIR REF_DIR EGOWAM: MODE 'killed' (after the kill) or 'final' (after
the rerun). Prints one line per problem ('FAIL ...' or 'WARN ...'); exit 1 on any FAIL."""
import csv, json, os, subprocess, sys, zipfile
mode, cur, ref, egowam = sys.argv[1:5]
fails, warns = [], []
WALL_KEYS = {"seconds", "created"}
TIMING_COLUMNS = {"samples_per_s", "loader_wait_s"}
HDF5_SIG = b"\x89HDF\r\n\x1a\n"

def files(top):
    out = {}
    for d, dirs, names in os.walk(top):
        for n in names:
            p = os.path.join(d, n)
            out[os.path.relpath(p, top)] = p
    return out

def is_temp(rel):
    return any(".tmp-" in part for part in rel.split(os.sep))

def volatile(rel):  # names whose content depends on the clock or on progress
    base = os.path.basename(rel)
    return (base.startswith("events.out.tfevents") or base.endswith((".png", ".mp4", ".md")) or
            base in ("timings.json", ".lock", "metrics.csv") or (mode == "killed" and base == "latest"))

def strip_wall(x):
    if isinstance(x, dict):
        return {k: strip_wall(v) for k, v in x.items() if k not in WALL_KEYS}
    if isinstance(x, list):
        return [strip_wall(v) for v in x]
    return x

def inspect(path):
    r = subprocess.run([egowam, "--threads", "1", "inspect", path], capture_output=True, text=True)
    return r.returncode, r.stdout.splitlines()[1:], (r.stderr.strip().splitlines() or [""])[-1]

def same(rel, a, b):
    """'' when the round's file a reads back like the reference's b, else why not."""
    base = os.path.basename(rel)
    with open(a, "rb") as f:
        da = f.read()
    with open(b, "rb") as f:
        db = f.read()
    if base.endswith(".json"):
        try:
            ja = json.loads(da)
        except ValueError as e:
            return f"not valid JSON ({e})"
        if strip_wall(ja) != strip_wall(json.loads(db)) and base not in ("timings.json",):
            return "JSON differs from the reference (wall-clock keys aside)"
        return ""
    if volatile(rel):
        return ""
    if base.endswith(".h5"):
        if not da.startswith(HDF5_SIG):
            return f"not an HDF5 file ({len(da)} bytes)"
        if len(da) != len(db):
            return f"{len(da)} bytes, the reference has {len(db)}"
        diff = sum(1 for x, y in zip(da, db) if x != y) if da != db else 0
        if diff > 256:
            return f"{diff} bytes differ from the reference (more than HDF5 timestamps)"
        if os.sep + "episodes" + os.sep in os.sep + rel:
            rc, out, err = inspect(a)
            if rc != 0:
                return f"egowam inspect fails: {err}"
            if out != inspect(b)[1]:
                return "egowam inspect summary differs from the reference's"
        return ""
    if base.endswith(".pt") and base != "trainer_state.pt":
        # torch::save of an optimiser keys its state by tensor addresses, so its bytes and
        # size differ between two uninterrupted runs too; compare what it stores: a sound zip
        # whose tensor records (members under data/) have the reference's CRCs and sizes.
        def records(path):
            with zipfile.ZipFile(path) as z:
                bad = z.testzip()
                return bad, sorted((i.CRC, i.file_size) for i in z.infolist() if "/data/" in i.filename)
        try:
            bad, mine = records(a)
        except (zipfile.BadZipFile, OSError) as e:
            return f"not a readable zip ({e})"
        if bad:
            return f"zip member {bad} fails its CRC"
        theirs = records(b)[1]
        if mine != theirs:
            return f"its {len(mine)} tensor records differ from the reference's {len(theirs)}"
        return ""
    if base.endswith(".csv") and mode == "killed":
        return ""
    return "" if da == db else f"differs from the reference ({len(da)} vs {len(db)} bytes)"

got, want = files(cur), files(ref)
temps = sorted(r for r in got if is_temp(r))
for rel, path in sorted(got.items()):
    if is_temp(rel) or (volatile(rel) and not rel.endswith(".json")):
        continue
    if rel not in want:
        fails.append(f"FAIL {rel}: under a final name, but the reference run has no such file")
        continue
    why = same(rel, path, want[rel])
    if why:
        fails.append(f"FAIL {rel}: {why}")
# Checkpoint folders under their final names hold every file of the reference's.
for d, dirs, names in os.walk(cur):
    rel = os.path.relpath(d, cur)
    if os.path.basename(d).startswith("step_") and not is_temp(rel):
        refdir = os.path.join(ref, rel)
        missing = sorted(set(os.listdir(refdir)) - set(names)) if os.path.isdir(refdir) else ["(no such reference)"]
        if missing:
            fails.append(f"FAIL {rel}: checkpoint under its final name lacks {', '.join(missing)}")
    if os.path.basename(d) == "checkpoints" and "latest" in names and not is_temp(rel):
        with open(os.path.join(d, "latest")) as f:
            name = f.read().strip()
        if not os.path.isdir(os.path.join(d, name)):
            fails.append(f"FAIL {rel}/latest names '{name}', which is not there")
    if "manifest.json" in names and not is_temp(rel):
        rc, out, err = inspect(d)
        if rc != 0:
            fails.append(f"FAIL {rel}: dataset folder does not inspect: {err}")
if mode == "final":
    for rel in sorted(set(want) - set(got)):
        if not volatile(rel) or rel.endswith(".json"):
            fails.append(f"FAIL {rel}: the reference has it, the rerun did not write it")
    for rel in temps:
        warns.append(f"WARN {rel}: temporary left after the rerun")
    for rel in sorted(r for r in got if os.path.basename(r) == "metrics.csv" and r in want):
        def rows(p):
            with open(p) as f:
                table = list(csv.reader(f))
            keep = [i for i, h in enumerate(table[0]) if h not in TIMING_COLUMNS] if table else []
            return [[row[i] if i < len(row) else "" for i in keep] for row in table]
        if rows(got[rel]) != rows(want[rel]):
            warns.append(f"WARN {rel}: rows differ from the reference's (timing columns aside)")
    # The final checkpoints, for the log.
    for rel in sorted(got):
        if rel.endswith("weights.safetensors") and rel in want:
            import hashlib
            h = hashlib.sha256(open(got[rel], "rb").read()).hexdigest()[:16]
            hr = hashlib.sha256(open(want[rel], "rb").read()).hexdigest()[:16]
            print(f"INFO {rel}: sha256 {h} (reference {hr})")
elif temps:
    print(f"INFO {len(temps)} temporaries after the kill (fine): {', '.join(temps[:4])}{' ...' if len(temps) > 4 else ''}")
for line in fails + warns:
    print(line)
sys.exit(1 if fails else 0)
PY

# --- the reference runs --------------------------------------------------------------------
declare -A ref_s
run_timed() {  # run_timed LOG CMD...: runs at nice, prints seconds (3 decimals); returns the exit code
  local log=$1 t0 t1 rc
  shift
  t0=$(date +%s.%N)
  nice -n "$nice_level" "$@" >"$log" 2>&1
  rc=$?
  t1=$(date +%s.%N)
  awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.3f", b - a}'
  return $rc
}
setup_fail() { echo "fault-inject: reference run of $1 failed (log $2):"; tail -5 "$2"; echo "fault-inject: 0 rounds, 1 failures"; exit 1; }
echo "reference runs:"
stage_cmd collect "$work/data/robot"
run_timed "$work/logs/ref-data-robot.log" "${cmd[@]}" >/dev/null || setup_fail "collect (robot data)" "$work/logs/ref-data-robot.log"
stage_cmd collect "$work/data/human"
cmd+=(--embodiment human --scenes wild)
run_timed "$work/logs/ref-data-human.log" "${cmd[@]}" >/dev/null || setup_fail "collect (human data)" "$work/logs/ref-data-human.log"
for stage in "${stages[@]}"; do
  stage_input "$stage"
  stage_cmd "$stage" "$work/cur/$stage"
  s=$(run_timed "$work/logs/ref-$stage.log" "${cmd[@]}") || setup_fail "$stage" "$work/logs/ref-$stage.log"
  ref_s[$stage]=$s
  mv "$work/cur/$stage" "$work/ref/$stage"
  echo "  $stage: ${s}s  (${cmd[*]})"
done

# --- the rounds ----------------------------------------------------------------------------
failures=0
declare -A n_stage f_stage killed_stage
for ((i = 1; i <= rounds; i++)); do
  stage=${stages[$(((i - 1) % ${#stages[@]}))]}
  n_stage[$stage]=$((${n_stage[$stage]:-0} + 1))
  delay=$(awk -v s="$((seed * 1000 + i))" -v t="${ref_s[$stage]}" 'BEGIN{srand(s); hi = t > 0.3 ? t : 0.3; printf "%.2f", 0.2 + rand() * (hi - 0.2)}')
  dir=$work/cur/$stage
  log=$work/logs/r$i-$stage
  stage_input "$stage"
  stage_cmd "$stage" "$dir"
  # Its own process group, so that the kill takes its helpers (gnuplot, workers) too.
  nice -n "$nice_level" setsid "${cmd[@]}" >"$log-killed.log" 2>&1 &
  pid=$!
  sleep "$delay"
  if kill -0 "$pid" 2>/dev/null; then
    kill -9 -- "-$pid" 2>/dev/null || kill -9 "$pid"
    what="killed at ${delay}s"
  else
    what="finished before the kill at ${delay}s"
  fi
  wait "$pid" 2>/dev/null
  rc_first=$?
  [[ $what == killed* ]] && killed_stage[$stage]=$((${killed_stage[$stage]:-0} + 1))
  ok=1
  notes=()
  check_killed=$("$py" "$work/fi_check.py" killed "$dir" "$work/ref/$stage" "$bin" 2>&1) || ok=0
  [ $ok -eq 0 ] && notes+=("(a) after the kill:" "$check_killed")
  rm -rf "$work/last-killed" && cp -a "$dir" "$work/last-killed" 2>/dev/null
  left=$(find "$dir" -type f 2>/dev/null | grep -vc '\.tmp-' || true)
  # Temporaries inside the folder, and beside it (a dataset is staged as <dir>.tmp-*).
  left_tmp=$(find "$dir" "$dir".tmp-* -maxdepth 0 2>/dev/null | grep -c '\.tmp-[^/]*$' || true)
  left_tmp=$((left_tmp + $(find "$dir" 2>/dev/null | grep -c '\.tmp-[^/]*$' || true)))
  rerun_cmd "$stage" "$dir"
  s=$(run_timed "$log-rerun.log" "${cmd[@]}")
  rc=$?
  if [ $rc -ne 0 ]; then
    ok=0
    notes+=("(b) the rerun ($rerun_what) exited $rc: $(tail -1 "$log-rerun.log")")
  fi
  check_final=$("$py" "$work/fi_check.py" final "$dir" "$work/ref/$stage" "$bin" 2>&1) || ok=0
  for t in "$dir".tmp-*; do
    [ -e "$t" ] && check_final+=$'\n'"WARN $(basename "$t"): temporary beside the folder left after the rerun" && rm -rf "$t"
  done
  [ $ok -eq 0 ] && notes+=("(c) after the rerun:" "$check_final")
  warn=$(echo "$check_final" | grep -c '^WARN' || true)
  if [ $ok -eq 1 ]; then
    echo "round $i/$rounds $stage: $what (exit $rc_first); left $left files + $left_tmp temporaries, after-kill check ok; rerun ($rerun_what) exit 0 in ${s}s; final check ok$([ "$warn" -gt 0 ] && echo ", $warn warnings")"
    # Warnings, and the last checkpoint's weights against the reference's (train: what the
    # rerun trained).
    echo "$check_final" | grep '^WARN' | sed 's/^/    /' | head -6
    echo "$check_final" | grep '^INFO .*weights' | tail -1 | sed 's/^/    /'
    [ "$stage" = train ] && grep -h '^trained steps' "$log-rerun.log" | sed 's/^/    rerun: /'
  else
    failures=$((failures + 1))
    f_stage[$stage]=$((${f_stage[$stage]:-0} + 1))
    mv "$work/last-killed" "$work/failed/r$i-$stage-killed"
    cp -a "$dir" "$work/failed/r$i-$stage-rerun"
    echo "round $i/$rounds $stage: $what (exit $rc_first) -> FAILURE (folders: $work/failed/r$i-$stage-{killed,rerun}, logs $log-*.log)"
    printf '%s\n' "${notes[@]}" | grep -v '^INFO' | sed 's/^/    /' | head -20
  fi
done

summary=""
for stage in "${stages[@]}"; do
  summary+=" $stage ${n_stage[$stage]:-0} (killed ${killed_stage[$stage]:-0}, failed ${f_stage[$stage]:-0});"
done
echo "per stage:${summary%;}; $(($(date +%s) - start_all)) s in all"
echo "fault-inject: $rounds rounds, $failures failures"
[ $failures -eq 0 ]

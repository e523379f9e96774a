#!/usr/bin/env bash
# A single-node SLURM cluster of the project's own (issue 48): for the SLURM tests and for
# trying `egowam study --launcher slurm` on one machine. Everything lives under DIR: its own
# slurm.conf, state, spool, logs and munge key and socket; the machine's /etc/slurm and
# /etc/munge are left alone. Needs root (slurmd runs jobs as their users) and Debian's
# slurm-wlm and munge (scripts/setup.sh installs them).
#
#   scripts/local-slurm.sh start DIR   start munged, slurmctld and slurmd; wait until the node is idle
#   scripts/local-slurm.sh stop DIR    stop them (jobs still running are killed)
#   scripts/local-slurm.sh env DIR     print the export line a shell needs (SLURM_CONF)
#
# `start` exits 0 also when a cluster cannot be started here (no root, no packages): it then
# writes the reason to DIR/unavailable, which the tests read to skip saying why.
set -euo pipefail

cmd=${1:-}
dir=${2:-}
[ -n "$cmd" ] && [ -n "$dir" ] || { echo "usage: $0 start|stop|env DIR" >&2; exit 2; }
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
conf=$dir/slurm.conf

unavailable() {
  echo "$*" > "$dir/unavailable"
  echo "local-slurm: cannot start a cluster here: $*" >&2
  exit 0
}

stop() {
  if [ -f "$conf" ] && [ -f "$dir/slurmctld.pid" ]; then
    SLURM_CONF=$conf scontrol shutdown >/dev/null 2>&1 || true
  fi
  for pidfile in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"; do
    [ -f "$pidfile" ] || continue
    pid=$(cat "$pidfile" 2>/dev/null || true)
    if [ -n "$pid" ]; then
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      kill -TERM "$pid" 2>/dev/null || true
    fi
    rm -f "$pidfile"
  done
}

case "$cmd" in
  env)
    echo "export SLURM_CONF=$conf"
    ;;
  stop)
    stop
    ;;
  start)
    rm -f "$dir/unavailable"
    [ "$(id -u)" = 0 ] || unavailable "not root (slurmd must run as root)"
    for tool in munged slurmctld slurmd sbatch squeue scontrol; do
      command -v "$tool" >/dev/null || unavailable "no $tool (install slurm-wlm and munge: scripts/setup.sh)"
    done
    stop
    mkdir -p "$dir/munge" "$dir/state" "$dir/spool" "$dir/log"
    chmod 700 "$dir/munge"
    # munged checks that no one else can write the folders above its socket and key.
    chmod go-w "$dir"
    if [ ! -s "$dir/munge/munge.key" ]; then
      dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 2>/dev/null
      chmod 400 "$dir/munge/munge.key"
    fi
    munged -f -S "$dir/munge/munge.socket" --key-file="$dir/munge/munge.key" --log-file="$dir/log/munged.log" \
      --pid-file="$dir/munge/munged.pid" --seed-file="$dir/munge/munged.seed" \
      || unavailable "munged did not start (see $dir/log/munged.log)"
    host=$(hostname -s)
    mem=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
    # Ports of its own, so that a machine's own SLURM (if any) is not disturbed.
    port=${EGOWAM_SLURM_PORT:-6917}
    cat > "$conf" <<EOF
# Written by scripts/local-slurm.sh: a one-node cluster for egowam's tests.
ClusterName=egowam
SlurmctldHost=$host
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MinJobAge=600
KillWait=5
NodeName=$host CPUs=$(nproc) RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
    export SLURM_CONF=$conf
    slurmctld -f "$conf" || unavailable "slurmctld did not start (see $dir/log/slurmctld.log)"
    slurmd -f "$conf" || unavailable "slurmd did not start (see $dir/log/slurmd.log)"
    for _ in $(seq 100); do
      if sinfo -h -o %t 2>/dev/null | grep -qx idle; then
        echo "local-slurm: one node ($host, $(nproc) CPUs) idle; export SLURM_CONF=$conf"
        exit 0
      fi
      sleep 0.2
    done
    unavailable "the node did not come up idle in 20 s (see $dir/log/)"
    ;;
  *)
    echo "usage: $0 start|stop|env DIR" >&2
    exit 2
    ;;
esac

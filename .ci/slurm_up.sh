#!/usr/bin/env bash
# A single-node SLURM cluster on this machine, for the tests in tests/slurm/: munge,
# slurmctld and slurmd on localhost from Debian's packages, started directly (no systemd).
#
# Idempotent: when `sinfo` already answers with the node up, it does nothing. Otherwise it
# installs slurm-wlm and munge when missing, stops the daemons it started before (by their pid
# files), clears their stale pid files, sockets and saved state, writes /etc/slurm/slurm.conf,
# starts munged, slurmctld and slurmd, and waits (at most SLURM_UP_TIMEOUT s, default 60) for
# the node to be idle. Needs root. Exits nonzero with the reason on failure.
#
# The node: this host's CPUs, RealMemory capped at 4000 MB; select/cons_tres with CR_Core, so
# that two 1-CPU jobs run side by side; no accounting; SlurmUser root.
set -uo pipefail

TIMEOUT=${SLURM_UP_TIMEOUT:-60}
CONF=/etc/slurm/slurm.conf
STATE=/var/spool/slurmctld
SPOOL=/var/spool/slurmd
LOGS=/var/log/slurm
CTLD_PID=/run/slurmctld.pid
SLURMD_PID=/run/slurmd.pid
MUNGE_RUN=/run/munge

fail() { echo "slurm_up: $*" >&2; exit 1; }
say() { echo "slurm_up: $*"; }

node_state() { timeout 10 sinfo -h -o %T 2>/dev/null | head -n1; }
node_up() { node_state | grep -qE '^(idle|mixed|allocated|completing)'; }

if command -v sinfo >/dev/null && node_up; then
  say "already up (node $(node_state))"
  exit 0
fi

[ "$(id -u)" = 0 ] || fail "needs root (installs packages, writes $CONF, starts the daemons)"

# --- packages -----------------------------------------------------------------------------
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
    || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
  command -v apt-get >/dev/null || fail "slurm-wlm / munge missing and no apt-get"
  export DEBIAN_FRONTEND=noninteractive
  say "installing slurm-wlm munge"
  apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null 2>&1 \
    || { apt-get update -q >/dev/null 2>&1 \
         && apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null 2>&1; } \
    || fail "apt-get install slurm-wlm munge failed"
fi

# --- stop what an earlier bring-up left, clear stale files -----------------------------------
# Only the daemons named by their own pid files, and only if the pid is still that program.
stop_pidfile() {  # pidfile program
  local pid
  pid=$(cat "$1" 2>/dev/null) || return 0
  if [ -n "$pid" ] && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$2" ]; then
    kill "$pid" 2>/dev/null
    for _ in $(seq 50); do [ -d "/proc/$pid" ] || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null
  fi
  rm -f "$1"
}
stop_pidfile "$SLURMD_PID" slurmd
stop_pidfile "$CTLD_PID" slurmctld
rm -rf "$STATE" "$SPOOL"
mkdir -p "$STATE" "$SPOOL" "$LOGS" /etc/slurm

# --- munge ---------------------------------------------------------------------------------
munge_ok() { munge -n 2>/dev/null | unmunge >/dev/null 2>&1; }
if ! munge_ok; then
  stop_pidfile "$MUNGE_RUN/munged.pid" munged
  rm -f "$MUNGE_RUN"/munge.socket.2*
  mkdir -p "$MUNGE_RUN" /etc/munge /var/lib/munge /var/log/munge
  if [ ! -s /etc/munge/munge.key ]; then
    if command -v mungekey >/dev/null; then
      mungekey --create --keyfile=/etc/munge/munge.key --force >/dev/null 2>&1
    else
      dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 2>/dev/null
    fi || fail "cannot create /etc/munge/munge.key"
  fi
  MUNGE_USER=root
  id munge >/dev/null 2>&1 && MUNGE_USER=munge
  chown -R "$MUNGE_USER:" /etc/munge /var/lib/munge /var/log/munge "$MUNGE_RUN"
  chmod 700 /etc/munge /var/log/munge && chmod 600 /etc/munge/munge.key && chmod 755 "$MUNGE_RUN"
  if [ "$MUNGE_USER" = root ]; then
    munged --force || fail "munged did not start"
  else
    runuser -u munge -- munged --force || fail "munged did not start"
  fi
  for _ in $(seq 50); do munge_ok && break; sleep 0.1; done
  munge_ok || fail "munged started but munge -n | unmunge fails (see /var/log/munge/munged.log)"
fi

# --- slurm.conf ----------------------------------------------------------------------------
HOST=$(hostname -s)
CPUS=$(nproc --all)
# The node as slurmd sees it (boards, sockets, cores, threads), memory capped for the tests.
NODE=$(slurmd -C 2>/dev/null | head -n1)
[ -n "$NODE" ] || NODE="NodeName=$HOST CPUs=$CPUS"
MEM=$(echo "$NODE" | sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p')
MEM=${MEM:-4000}; [ "$MEM" -gt 4000 ] && MEM=4000
NODE=$(echo "$NODE" | sed 's/ RealMemory=[0-9]*//; s/ UpTime=.*//')
cat > "$CONF" <<EOF
# Written by sasgen's .ci/slurm_up.sh: a single-node test cluster.
ClusterName=sasgen-ci
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$STATE
SlurmdSpoolDir=$SPOOL
SlurmctldPidFile=$CTLD_PID
SlurmdPidFile=$SLURMD_PID
SlurmctldLogFile=$LOGS/slurmctld.log
SlurmdLogFile=$LOGS/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
$NODE RealMemory=$MEM State=UNKNOWN
PartitionName=debug Default=YES Nodes=ALL MaxTime=INFINITE State=UP
EOF

# --- daemons -------------------------------------------------------------------------------
# -c: start from a clean state (no jobs or node states saved by an earlier cluster).
slurmctld -c || fail "slurmctld did not start (see $LOGS/slurmctld.log)"
slurmd -c || fail "slurmd did not start (see $LOGS/slurmd.log)"

for _ in $(seq "$TIMEOUT"); do
  if node_up; then
    say "up: node $HOST $(node_state), $CPUS CPUs, ${MEM} MB, partition debug"
    exit 0
  fi
  sleep 1
done
fail "node not idle after ${TIMEOUT} s (sinfo: '$(node_state)'; logs in $LOGS)"

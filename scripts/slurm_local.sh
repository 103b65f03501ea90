#!/usr/bin/env bash
# A real single-node Slurm on this Debian machine, for the Slurm executor's test and for trying
# `zerobot sweep --executor slurm` by hand: munge and Slurm from Debian's packages (slurm-wlm,
# munge), slurmctld and slurmd on localhost, a minimal slurm.conf (no accounting database, no
# cgroups). Needs root.
#
#   scripts/slurm_local.sh start    # install what is missing, write the config, start, wait for the node
#   scripts/slurm_local.sh stop
#   scripts/slurm_local.sh status
#
# Exits non-zero, saying why, when Slurm cannot be brought up: callers (CI) must not go on.
set -euo pipefail

conf_dir=/etc/slurm
state=/var/spool/slurm-local
log=/var/log/slurm-local

die() { echo "slurm_local: $*" >&2; exit 1; }

install() {
  if command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null; then
    return
  fi
  [ "$(id -u)" -eq 0 ] || die "installing slurm-wlm and munge needs root"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq || die "apt-get update failed"
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null \
    || die "apt-get install slurm-wlm munge failed"
}

start_munge() {
  if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    return
  fi
  mkdir -p /etc/munge /var/lib/munge /var/log/munge /run/munge
  if [ ! -s /etc/munge/munge.key ]; then
    if command -v mungekey >/dev/null; then
      mungekey --create --force --keyfile=/etc/munge/munge.key
    else
      dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
  fi
  chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge 2>/dev/null || true
  chmod 700 /etc/munge /var/lib/munge /var/log/munge
  chmod 400 /etc/munge/munge.key
  chmod 755 /run/munge
  if id munge >/dev/null 2>&1; then
    runuser -u munge -- /usr/sbin/munged || die "munged did not start"
  else
    /usr/sbin/munged --force || die "munged did not start"
  fi
  for _ in $(seq 50); do
    munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && return
    sleep 0.1
  done
  die "munge does not answer (munge -n | unmunge)"
}

write_conf() {
  local host cpus memory
  host=$(hostname -s)
  cpus=$(nproc)
  memory=$(awk '/MemTotal/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)
  mkdir -p "$conf_dir" "$state/ctld" "$state/d" "$log"
  cat > "$conf_dir/slurm.conf" <<CONF
# Written by zerobot's scripts/slurm_local.sh: one node, this machine.
ClusterName=zerobot-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/d
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$log/slurmctld.log
SlurmdLogFile=$log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MaxArraySize=10001
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=10
Waittime=0
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
CONF
}

running() { pgrep -x "$1" >/dev/null 2>&1; }

start() {
  install
  start_munge
  write_conf
  running slurmctld || slurmctld || die "slurmctld did not start (see $log/slurmctld.log)"
  running slurmd || slurmd || die "slurmd did not start (see $log/slurmd.log)"
  local host
  host=$(hostname -s)
  for _ in $(seq 120); do
    if sinfo -h -n "$host" -o '%T' 2>/dev/null | grep -Eq '^(idle|mixed|allocated)'; then
      scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true
      echo "slurm_local: node $host is up: $(sinfo -h -o '%P %D %T %c CPUs')"
      return
    fi
    sinfo -h -n "$host" -o '%T' 2>/dev/null | grep -Eq 'down|drain' \
      && scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true
    sleep 0.5
  done
  tail -n 20 "$log/slurmctld.log" "$log/slurmd.log" >&2 || true
  die "the node did not come up within 60 s"
}

stop() {
  for daemon in slurmd slurmctld; do
    if [ -f "$state/$daemon.pid" ]; then
      kill "$(cat "$state/$daemon.pid")" 2>/dev/null || true
    fi
  done
}

case "${1:-start}" in
  start) start ;;
  stop) stop ;;
  status) sinfo && squeue ;;
  *) die "usage: $0 start|stop|status" ;;
esac

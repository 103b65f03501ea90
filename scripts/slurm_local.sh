#!/usr/bin/env bash
# A real single-node Slurm on this Debian machine, for the Slurm executor's test and for trying
# `zerobot sweep --executor slurm` by hand: munge and Slurm from Debian's packages (slurm-wlm,
# munge), slurmctld and slurmd on localhost, a minimal slurm.conf (no accounting database, no
# cgroups). Needs root.
#
#   scripts/slurm_local.sh start [--instance NAME] [--fresh]   # install what is missing, write the
#                                                              # config, start, wait for the node
#   scripts/slurm_local.sh stop [--instance NAME]
#   scripts/slurm_local.sh status [--instance NAME]
#   scripts/slurm_local.sh conf [--instance NAME]              # print the instance's slurm.conf path
#
# Instances. The default one (`local`) is the machine's Slurm: /etc/slurm/slurm.conf, the default
# ports, state under /var/spool/slurm-local, kept across restarts (a restarted controller recovers
# its queue, as a cluster's would, and job ids never repeat). Any other NAME is a separate Slurm
# beside it: /etc/slurm-NAME/slurm.conf, its own state, logs and ports, its own queue. Clients
# reach it with `export SLURM_CONF=$(scripts/slurm_local.sh conf --instance NAME)`. `--fresh`
# stops the instance and deletes its state first, so it starts with an empty queue: for throwaway
# instances only (CI's test), since it restarts job ids at 1 and a sweep directory that recorded
# an earlier job of that instance would meet the number again.
#
# Exits non-zero, saying why, when Slurm cannot be brought up: callers (CI) must not go on.
set -euo pipefail

command_name=${1:-start}
[ $# -gt 0 ] && shift
instance=local
fresh=0
while [ $# -gt 0 ]; do
  case "$1" in
    --instance) instance=${2:?"--instance needs a name"}; shift 2 ;;
    --instance=*) instance=${1#--instance=}; shift ;;
    --fresh) fresh=1; shift ;;
    *) echo "slurm_local: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
case "$instance" in
  ''|*[!A-Za-z0-9_-]*) echo "slurm_local: an instance name is letters, digits, '-' or '_'" >&2; exit 2 ;;
esac

if [ "$instance" = local ]; then
  conf_dir=/etc/slurm
  ctld_port=6817
  slurmd_port=6818
else
  conf_dir=/etc/slurm-$instance
  # Two ports of their own, derived from the name, away from the default ones.
  ctld_port=$((20000 + $(printf '%s' "$instance" | cksum | cut -d' ' -f1) % 10000 * 2))
  slurmd_port=$((ctld_port + 1))
fi
conf=$conf_dir/slurm.conf
state=/var/spool/slurm-$instance
log=/var/log/slurm-$instance
# This script's own sinfo/scontrol talk to this instance.
export SLURM_CONF=$conf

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
  # Job ids that a fresh machine's Slurm does not repeat: sweep directories are committed with
  # the ids of the jobs that ran their cells, and a resubmission asks Slurm about those ids, so a
  # new controller starting again at 1 could meet an old id queued for something else. The first
  # id is the minutes since the epoch (about 29 million in 2026, under Slurm's MaxJobId of
  # 67,043,328), fixed when the instance's state is created.
  if [ ! -s "$state/first_job_id" ]; then
    echo $(( $(date +%s) / 60 % 60000000 )) > "$state/first_job_id"
  fi
  cat > "$conf.tmp" <<CONF
# Written by zerobot's scripts/slurm_local.sh, instance $instance: one node, this machine.
ClusterName=zerobot-$instance
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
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
FirstJobId=$(cat "$state/first_job_id")
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=10
Waittime=0
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
CONF
  mv "$conf.tmp" "$conf"
}

# Whether this instance's daemon runs: its pid file names a live process of that name (a
# `pgrep` by name would also find another instance's daemon).
running() {
  local pid
  [ -f "$state/$1.pid" ] || return 1
  pid=$(cat "$state/$1.pid" 2>/dev/null) || return 1
  [ -n "$pid" ] && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$1" ]
}

start() {
  install
  start_munge
  [ "$fresh" -eq 1 ] && { stop; rm -rf "$state"; }
  write_conf
  running slurmctld || slurmctld -f "$conf" || die "slurmctld did not start (see $log/slurmctld.log)"
  running slurmd || slurmd -f "$conf" || die "slurmd did not start (see $log/slurmd.log)"
  local host
  host=$(hostname -s)
  for _ in $(seq 120); do
    if sinfo -h -n "$host" -o '%T' 2>/dev/null | grep -Eq '^(idle|mixed|allocated)'; then
      echo "slurm_local: instance $instance ($conf), node $host is up: $(sinfo -h -o '%P %D %T %c CPUs'), $(squeue -h -r | wc -l) array tasks or jobs queued"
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
  local daemon
  for daemon in slurmd slurmctld; do
    if running "$daemon"; then
      kill "$(cat "$state/$daemon.pid")" 2>/dev/null || true
      for _ in $(seq 100); do
        running "$daemon" || break
        sleep 0.1
      done
      running "$daemon" && die "$daemon (pid $(cat "$state/$daemon.pid")) did not stop within 10 s"
    fi
  done
  return 0
}

case "$command_name" in
  start) start ;;
  stop) stop ;;
  status) sinfo && squeue ;;
  conf) echo "$conf" ;;
  *) echo "usage: $0 start|stop|status|conf [--instance NAME] [--fresh]" >&2; exit 2 ;;
esac

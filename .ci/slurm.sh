#!/usr/bin/env bash
# Single-node Slurm (Debian 12, slurm-wlm 22.05) for CI and the test suite, without systemd.
# Recipe and pitfalls: slurm-local.md in the project's shared notes (beside the repository).
#
# Usage (as root): .ci/slurm.sh install|start|stop|status
#   install  apt-get the daemons, munge and libpmix-dev (before slurmd ever starts: pitfall 2)
#   start    munged (falls back to auth/none if munge cannot work), slurmctld, slurmd; waits for
#            the node to be idle; does nothing if Slurm already answers
#   stop     SIGTERM to each daemon whose pidfile this script knows, SIGKILL after 10 s
#   status   sinfo and squeue
# Env: SLURM_AUTH=munge|none (default munge)
set -euo pipefail

AUTH=${SLURM_AUTH:-munge}
CONF=/etc/slurm/slurm.conf
MARKER="# written by lmpgran .ci/slurm.sh"
PIDFILES=(/run/slurmd.pid /run/slurmctld.pid /run/munge/munged.pid)

install() {
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  # libpmix-dev ships the unversioned libpmix.so that Slurm's mpi_pmix plugin dlopen()s
  apt-get install -y -qq --no-install-recommends \
      slurmctld slurmd slurm-client munge libpmix-dev >/dev/null
}

write_conf() {
  local node cpus mem
  node=$(hostname -s)
  cpus=$(slurmd -C | sed -n 's/.*CPUs=\([0-9]*\).*/\1/p')
  mem=$(slurmd -C | sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p')
  mem=$(( mem * 95 / 100 ))        # never drained for "Low RealMemory"
  mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
  # batch_sched_delay=0: array tasks that wait for a free CPU start ~1 s after one ends, not ~3 s
  if [ -e "$CONF" ] && ! grep -q "^$MARKER" "$CONF"; then
    echo "$CONF exists and was not written by this script: not touching it" >&2
    return 1
  fi
  cat > "$CONF" <<EOC
$MARKER
ClusterName=ci
SlurmctldHost=${node}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/${AUTH}
CredType=cred/${AUTH}
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0
ReturnToService=2
MinJobAge=300
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
NodeName=${node} NodeAddr=127.0.0.1 CPUs=${cpus} RealMemory=${mem} State=UNKNOWN
PartitionName=debug Nodes=${node} Default=YES MaxTime=INFINITE State=UP
EOC
}

start_munge() {  # 0 when munged runs and a credential round-trips
  command -v munged >/dev/null || return 1
  if [ ! -s /etc/munge/munge.key ]; then
    mungekey --create --keyfile=/etc/munge/munge.key || return 1
    chown munge:munge /etc/munge/munge.key && chmod 400 /etc/munge/munge.key
  fi
  mkdir -p /run/munge && chown munge:munge /run/munge && chmod 755 /run/munge
  alive /run/munge/munged.pid || runuser -u munge -- /usr/sbin/munged || return 1
  munge -n | unmunge >/dev/null
}

alive() {  # the PID in pidfile $1 is a running process
  [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null
}

start() {
  # scontrol ping answers at once; sinfo retries for ~9 s while no slurmctld runs
  if scontrol ping >/dev/null 2>&1; then echo "slurm already up"; return 0; fi
  if [ "$AUTH" = munge ] && ! start_munge; then
    echo "munge unavailable: falling back to auth/none" >&2
    AUTH=none
  fi
  write_conf
  # -c: no job state from an earlier cluster on this machine (a leftover job keeps the node from idle)
  alive /run/slurmctld.pid || /usr/sbin/slurmctld -c
  alive /run/slurmd.pid || /usr/sbin/slurmd
  for _ in $(seq 1 100); do
    scontrol ping >/dev/null 2>&1 &&
      [ "$(sinfo -h -n "$(hostname -s)" -o %T 2>/dev/null)" = idle ] && { echo "slurm up (auth/${AUTH})"; return 0; }
    sleep 0.2
  done
  echo "slurm did not become ready" >&2
  tail -n 30 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2
  return 1
}

stop_pidfile() {  # end the one process recorded in pidfile $1; SIGKILL if it hangs (pitfall 2)
  local file=$1 pid
  [ -s "$file" ] || return 0
  pid=$(cat "$file")
  if kill "$pid" 2>/dev/null; then
    for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
    kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null
  fi
  rm -f "$file"
}

stop() {
  for file in "${PIDFILES[@]}"; do stop_pidfile "$file"; done
}

case ${1:-} in
  install) install ;;
  start) start ;;
  stop) stop ;;
  status) sinfo; squeue ;;
  *) echo "usage: $0 install|start|stop|status" >&2; exit 2 ;;
esac

#!/usr/bin/env bash
# Starts a one-machine Slurm (munged, slurmctld, slurmd) for tests/slurm.rs.
#
# Installs Debian's `slurm-wlm` and `munge` when missing, writes a minimal slurm.conf (this host is
# controller and the only compute node, with all its CPUs), and starts the three daemons without
# systemd. Idempotent: does nothing when a controller already answers. Never fatal: on any failure
# it prints a warning and exits 0, and the Slurm test then skips with a printed reason.
set -uo pipefail

warn() {
  echo "warning: slurm-up: $*; the Slurm test will be skipped" >&2
  exit 0
}

if command -v sinfo >/dev/null 2>&1 && timeout 10 sinfo -h >/dev/null 2>&1; then
  echo "slurm-up: a Slurm controller already answers"
  exit 0
fi
[ "$(id -u)" = 0 ] || warn "not root, cannot install or start Slurm"

if ! command -v slurmctld >/dev/null 2>&1 || ! command -v slurmd >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null) \
    || warn "could not install slurm-wlm and munge"
fi

host=$(hostname -s)
cpus=$(nproc)
mem_total=$(free -m | awk '/^Mem:/ {print $2}')
mem=$((mem_total * 9 / 10))
[ "$mem" -ge 1 ] || mem=1

# munge: a key, its run folder, the daemon (as user munge, as the Debian service does).
mkdir -p /etc/munge /var/lib/munge /var/log/munge /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  if command -v mungekey >/dev/null 2>&1; then
    mungekey --create --force >/dev/null 2>&1 || dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 2>/dev/null
  else
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 2>/dev/null
  fi
fi
if id munge >/dev/null 2>&1; then
  chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge
  chmod 0700 /etc/munge /var/lib/munge /var/log/munge
  chmod 0755 /run/munge
  chmod 0400 /etc/munge/munge.key
fi
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  if id munge >/dev/null 2>&1; then
    runuser -u munge -- /usr/sbin/munged 2>/dev/null || /usr/sbin/munged --force || warn "munged did not start"
  else
    /usr/sbin/munged --force || warn "munged did not start"
  fi
  for _ in $(seq 1 20); do
    munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break
    sleep 0.5
  done
  munge -n 2>/dev/null | unmunge >/dev/null 2>&1 || warn "munge does not answer"
fi

# slurm.conf: this host is the controller and the one node; no accounting, no cgroups.
conf_dir=/etc/slurm
mkdir -p "$conf_dir" /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
cat >"$conf_dir/slurm.conf" <<CONF
# Written by rodbox .ci/slurm-up.sh: a one-machine Slurm for tests.
ClusterName=rodbox-ci
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
ReturnToService=2
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
SlurmctldTimeout=30
SlurmdTimeout=60
InactiveLimit=0
KillWait=5
MinJobAge=300
MaxArraySize=10001
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF

pgrep -x slurmctld >/dev/null 2>&1 || slurmctld || warn "slurmctld did not start (see /var/log/slurm/slurmctld.log)"
pgrep -x slurmd >/dev/null 2>&1 || slurmd || warn "slurmd did not start (see /var/log/slurm/slurmd.log)"
for _ in $(seq 1 60); do
  state=$(timeout 5 sinfo -h -n "$host" -o %t 2>/dev/null | head -n1)
  case "$state" in
    idle* | mix* | alloc*) break ;;
    down* | drain*) scontrol update NodeName="$host" State=RESUME >/dev/null 2>&1 || true ;;
  esac
  sleep 1
done
case "$state" in
  idle* | mix* | alloc*) echo "slurm-up: node $host ($cpus CPUs, ${mem} MB) is $state" ;;
  *) warn "node $host is '${state:-unknown}' (see /var/log/slurm/)" ;;
esac

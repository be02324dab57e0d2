#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for the end-to-end test of submit.sh:
# Debian's munge and slurm-wlm (installed if missing), slurmctld and slurmd as root,
# one node with this machine's cores in one partition. Needs root.
# Usage: scripts/slurm/local-cluster.sh [start|stop]   (start: waits until the node is idle)
set -euo pipefail
action=${1:-start}
state=${SLURM_LOCAL_STATE:-/var/tmp/stickslip-slurm}
stop() {
  for d in slurmd slurmctld munged; do pkill -x "$d" 2>/dev/null || true; done
  # Wait until they are gone, so that a restart finds its ports free.
  for _ in $(seq 50); do
    pgrep -x slurmd >/dev/null || pgrep -x slurmctld >/dev/null || pgrep -x munged >/dev/null || return 0
    sleep 0.1
  done
}
case "$action" in
  stop) stop; exit 0 ;;
  start) ;;
  *) echo "usage: local-cluster.sh [start|stop]" >&2; exit 2 ;;
esac

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi
stop

# munge: a key and the daemon (Slurm authenticates every message with it).
mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
if [ ! -s /etc/munge/munge.key ]; then
  mungekey --create --keyfile=/etc/munge/munge.key 2>/dev/null || dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge
chmod 0700 /etc/munge /var/lib/munge /var/log/munge
chmod 0400 /etc/munge/munge.key
chmod 0755 /run/munge
runuser -u munge -- munged --force

host=$(hostname -s)
cpus=$(nproc)
memory=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
# A fresh state each start: no job or node state of an earlier cluster comes back.
rm -rf "$state"
mkdir -p /etc/slurm "$state/ctld" "$state/d"
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=stickslip-local
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/d
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/slurmctld.log
SlurmdLogFile=$state/slurmd.log
ReturnToService=2
NodeName=$host CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld
slurmd
for _ in $(seq 300); do
  if sinfo -h -o '%T' 2>/dev/null | grep -qx idle; then
    echo "slurm is up: one node ($host, $cpus cores) in partition local"
    exit 0
  fi
  sleep 0.1
done
echo "slurm did not come up; its logs:" >&2
tail -n 20 "$state/slurmctld.log" "$state/slurmd.log" >&2 || true
exit 1

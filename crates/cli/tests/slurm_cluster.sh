#!/usr/bin/env bash
# A one-node Slurm cluster (munge, slurmctld, slurmd; generated slurm.conf; state under DIR) in
# the current network namespace, and launch_scripts/slurm_paper.sh submitted to it as a job array
# of 3 shards over PRESET=smoke, then its merge job (afterok). Used by tests/slurm.rs, which runs
# it in a private namespace with only loopback. Daemons are stopped on exit.
#
#   slurm_cluster.sh DIR REPO SARCOACH_BIN
set -euo pipefail
T=$1; R=$2; BIN=$3
mkdir -p $T/state $T/spool $T/munge $T/out
ip link set lo up
# Slurm resolves its listening address with AI_ADDRCONFIG, which needs a non-loopback address
# configured: one on lo, inside this private namespace (nothing leaves it).
ip addr add 10.254.0.1/32 dev lo
mungekey --create --keyfile=$T/munge/munge.key --force
chmod 600 $T/munge/munge.key
stop() {
    SLURM_CONF=$T/slurm.conf scontrol shutdown >/dev/null 2>&1 || true
    for p in $T/slurmd.pid $T/slurmctld.pid $T/munge/pid; do [ -f $p ] && kill "$(cat $p)" 2>/dev/null || true; done
}
trap stop EXIT
munged --force --key-file=$T/munge/munge.key --socket=$T/munge/sock --pid-file=$T/munge/pid --log-file=$T/munge/log --seed-file=$T/munge/seed || { echo munged failed; cat $T/munge/log; exit 1; }
cat > $T/slurm.conf <<CONF
ClusterName=sarcoachtest
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$T/munge/sock
CredType=cred/munge
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MpiDefault=none
NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 RealMemory=4000 State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$T/slurm.conf
slurmctld -i || { echo slurmctld failed; cat $T/slurmctld.log; exit 1; }
slurmd -N localhost || { echo slurmd failed; cat $T/slurmd.log; exit 1; }
for i in $(seq 60); do sinfo -h -o %t 2>/dev/null | grep -q idle && break; sleep 0.5; done
sinfo -h -o "%n %t" | grep -q "localhost idle" || { echo "the node never came up"; sinfo; tail -20 $T/slurmd.log; exit 1; }
cd $R
J=$(sbatch --parsable --array=0-2 --cpus-per-task=1 --mem=500M --output=$T/slurm-%A_%a.out --export=ALL,PRESET=smoke,OUT=$T/out,SHARDS=3,SARCOACH_BIN=$BIN launch_scripts/slurm_paper.sh) || exit 1
M=$(sbatch --parsable --dependency=afterok:$J --cpus-per-task=1 --mem=500M --output=$T/merge.out --export=ALL,PRESET=smoke,OUT=$T/out,SHARDS=3,MERGE=1,SARCOACH_BIN=$BIN launch_scripts/slurm_paper.sh) || exit 1
echo "array $J merge $M"
for i in $(seq 600); do [ -z "$(squeue -h)" ] && break; sleep 0.5; done
[ -z "$(squeue -h)" ] || { echo "jobs still queued after 300 s:"; squeue; exit 1; }

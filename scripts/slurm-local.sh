#!/usr/bin/env bash
# A one-node SLURM cluster on this machine, for the tests and for a user who wants to try
# the sweep runner's `--cluster slurm` before a real cluster (docs/sweeps.md):
#
#   scripts/slurm-local.sh start     install slurm-wlm and munge if missing, write a
#                                    minimal slurm.conf for this machine into DIR, start
#                                    munged, slurmctld and slurmd, wait until the node is
#                                    idle, print the line to export
#   scripts/slurm-local.sh env       print `export SLURM_CONF=DIR/slurm.conf`
#   scripts/slurm-local.sh status    sinfo and squeue of the local cluster
#   scripts/slurm-local.sh stop      cancel its jobs, stop the three daemons by their own
#                                    process ids (DIR/*.pid), wait until they are gone
#
# DIR is $FDEM_SLURM_DIR (default /tmp/fdem-slurm-$UID): the configuration, the munge key
# and socket, the daemons' state, spool, logs and pid files; nothing outside it is
# touched (the system's /etc/slurm and munge stay as they are). The controller and the
# node daemon listen on $FDEM_SLURM_PORTS (default 6817,6818). It needs root (slurmd runs
# the jobs as their users) and no cgroups: ProctrackType=proctrack/linuxproc,
# TaskPlugin=task/none. The node has this machine's cores and memory, one partition
# `local` (the default). KillWait is 10 s: at a job's time limit or a scancel its
# processes get SIGTERM, then SIGKILL 10 s later (real clusters: often 30 s).
set -euo pipefail
DIR=${FDEM_SLURM_DIR:-/tmp/fdem-slurm-$(id -u)}
PORTS=${FDEM_SLURM_PORTS:-6817,6818}
CTLD_PORT=${PORTS%,*}
SLURMD_PORT=${PORTS#*,}
CONF=$DIR/slurm.conf
export SLURM_CONF=$CONF

die() {
    echo "slurm-local: $*" >&2
    exit 1
}

install_packages() {
    local missing=()
    for cmd in slurmctld slurmd munged sbatch; do
        command -v "$cmd" >/dev/null 2>&1 || [ -x "/usr/sbin/$cmd" ] || missing+=("$cmd")
    done
    [ ${#missing[@]} -eq 0 ] && return 0
    command -v apt-get >/dev/null 2>&1 || die "no ${missing[*]} here and no apt-get to install slurm-wlm and munge"
    local sudo=()
    [ "$(id -u)" -ne 0 ] && sudo=(sudo)
    echo "slurm-local: installing slurm-wlm and munge (missing: ${missing[*]})" >&2
    if ! "${sudo[@]}" apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null; then
        "${sudo[@]}" apt-get update -q >/dev/null
        "${sudo[@]}" apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null
    fi
}

pid_alive() {
    local f=$1
    [ -f "$f" ] && kill -0 "$(cat "$f")" 2>/dev/null
}

write_conf() {
    local host cpus mem_mb
    host=$(hostname -s)
    cpus=$(nproc)
    # the memory slurmd may hand out: the machine's, less 1 GiB for the system
    mem_mb=$(awk '/^MemTotal:/ {m = int($2 / 1024) - 1024; print (m > 512 ? m : 512)}' /proc/meminfo)
    mkdir -p "$DIR/state" "$DIR/spool" "$DIR/log" "$DIR/munge"
    chmod 700 "$DIR/munge"
    cat >"$CONF" <<EOF
# Written by scripts/slurm-local.sh: a one-node SLURM on $host for fdem's tests.
ClusterName=fdemlocal
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$DIR/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool/slurmd-%n
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
JobContainerType=job_container/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
KillWait=10
MinJobAge=5
InactiveLimit=0
SlurmctldTimeout=30
SlurmdTimeout=60
MessageTimeout=10
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
}

start() {
    install_packages
    if pid_alive "$DIR/slurmctld.pid" || pid_alive "$DIR/slurmd.pid" || pid_alive "$DIR/munged.pid"; then
        die "a local SLURM is running from $DIR already (scripts/slurm-local.sh stop first)"
    fi
    [ "$(id -u)" -eq 0 ] || die "the local SLURM needs root (slurmd starts the jobs as their users); run it with sudo"
    for port in "$CTLD_PORT" "$SLURMD_PORT"; do
        if (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then
            die "port $port is in use (another SLURM?): set FDEM_SLURM_PORTS=CTLD,SLURMD"
        fi
    done
    write_conf
    local munged=/usr/sbin/munged
    command -v munged >/dev/null 2>&1 && munged=$(command -v munged)
    if [ ! -f "$DIR/munge/munge.key" ]; then
        dd if=/dev/urandom of="$DIR/munge/munge.key" bs=1024 count=1 status=none
    fi
    chmod 400 "$DIR/munge/munge.key"
    "$munged" --key-file="$DIR/munge/munge.key" --socket="$DIR/munge/munge.socket" \
        --pid-file="$DIR/munged.pid" --log-file="$DIR/log/munged.log" \
        --seed-file="$DIR/munge/munge.seed" --force ||
        die "munged did not start: $(tail -n 5 "$DIR/log/munged.log" 2>/dev/null)"
    local sbin=/usr/sbin
    "$sbin/slurmctld" -f "$CONF" || die "slurmctld did not start: $(tail -n 5 "$DIR/log/slurmctld.log" 2>/dev/null)"
    "$sbin/slurmd" -f "$CONF" || die "slurmd did not start: $(tail -n 5 "$DIR/log/slurmd.log" 2>/dev/null)"
    local state=""
    for _ in $(seq 1 120); do
        state=$(sinfo -h -o %t 2>/dev/null | head -n 1 || true)
        [ "$state" = "idle" ] && break
        sleep 0.5
    done
    if [ "$state" != "idle" ]; then
        stop >/dev/null 2>&1 || true
        die "the node did not become idle in 60 s (state '${state:-none}'); logs in $DIR/log"
    fi
    echo "slurm-local: running (node $(hostname -s), $(nproc) cores, partition local); use it with:"
    echo "export SLURM_CONF=$CONF"
}

stop_pid() {
    local name=$1 f=$DIR/$1.pid
    pid_alive "$f" || { rm -f "$f"; return 0; }
    local pid
    pid=$(cat "$f")
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 1 100); do
        kill -0 "$pid" 2>/dev/null || { rm -f "$f"; return 0; }
        sleep 0.1
    done
    echo "slurm-local: $name ($pid) did not stop in 10 s: SIGKILL" >&2
    kill -KILL "$pid" 2>/dev/null || true
    rm -f "$f"
}

stop() {
    [ -f "$CONF" ] || { echo "slurm-local: nothing in $DIR"; return 0; }
    if pid_alive "$DIR/slurmctld.pid"; then
        scancel --full --quiet --user="$(id -un)" 2>/dev/null || true
        for _ in $(seq 1 30); do
            [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
            sleep 0.5
        done
    fi
    stop_pid slurmd
    stop_pid slurmctld
    stop_pid munged
    echo "slurm-local: stopped ($DIR)"
}

case ${1:-} in
    start) start ;;
    stop) stop ;;
    env) echo "export SLURM_CONF=$CONF" ;;
    status)
        sinfo
        squeue
        ;;
    *)
        sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'
        exit 2
        ;;
esac

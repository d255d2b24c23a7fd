#!/usr/bin/env bash
# A real single-node Slurm cluster on this machine, for the render farm's
# tests (tests/slurm.rs) and for trying the recipe by hand:
#
#   tests/slurm/cluster.sh start DIR   write DIR/slurm.conf (this machine
#                                      only, state and logs in DIR), start
#                                      munged, slurmctld and slurmd, and
#                                      wait until the node is idle
#   tests/slurm/cluster.sh stop DIR    cancel its jobs and stop the three
#                                      daemons it started (by their PIDs)
#   tests/slurm/cluster.sh run DIR COMMAND...
#                                      start, run COMMAND with SLURM_CONF
#                                      set, stop, also when COMMAND fails
#
# Clients find the cluster with SLURM_CONF=DIR/slurm.conf. Needs root (the
# daemons run as root), and the Debian packages slurm-wlm and munge. The
# ports are free ones picked at start, so this cluster leaves any other
# alone. A failed start stops what it started and shows the daemons' logs.
set -uo pipefail

usage() {
    echo "usage: $0 start DIR | stop DIR | run DIR COMMAND..." >&2
    exit 2
}
[ $# -ge 2 ] || usage
action="$1"
dir="$2"
shift 2

for prog in munged slurmctld slurmd sinfo scontrol; do
    if ! command -v "$prog" >/dev/null 2>&1 && ! [ -x "/usr/sbin/$prog" ]; then
        echo "cluster.sh: $prog is not installed (apt-get install slurm-wlm munge)" >&2
        exit 3
    fi
done
export PATH="$PATH:/usr/sbin"

# A TCP port nothing listens on, below the kernel's range of ports for
# outgoing connections, so no client's socket can take it before its daemon
# binds it.
free_port() {
    local p low=32768
    read -r low _ </proc/sys/net/ipv4/ip_local_port_range 2>/dev/null || true
    [ "$low" -gt 11000 ] || low=32768
    for p in $(shuf -i 10000-$((low - 1)) -n 50); do
        if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then
            echo "$p"
            return 0
        fi
    done
    return 1
}

# Stops the process whose PID is in file $1, if it is still running, and
# waits up to 10 s for it to go.
stop_pid_file() {
    local pid
    [ -f "$1" ] || return 0
    pid="$(cat "$1")"
    [ -n "$pid" ] || return 0
    kill "$pid" 2>/dev/null || return 0
    for _ in $(seq 100); do
        kill -0 "$pid" 2>/dev/null || return 0
        sleep 0.1
    done
    kill -KILL "$pid" 2>/dev/null
}

stop() {
    export SLURM_CONF="$dir/slurm.conf"
    if [ -f "$dir/slurmctld.pid" ] && kill -0 "$(cat "$dir/slurmctld.pid")" 2>/dev/null; then
        # Jobs first: their processes belong to the cluster. Slurm kills
        # what is left of them KillWait seconds after the signal.
        scancel --quiet --full --user "$(id -un)" 2>/dev/null
        for _ in $(seq 100); do
            [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
            sleep 0.2
        done
    fi
    stop_pid_file "$dir/slurmd.pid"
    stop_pid_file "$dir/slurmctld.pid"
    stop_pid_file "$dir/munge/munged.pid"
}

show_logs() {
    for log in "$dir/munge/munged.log" "$dir/slurmctld.log" "$dir/slurmd.log"; do
        [ -f "$log" ] || continue
        echo "--- $log (end):" >&2
        tail -15 "$log" >&2
    done
}

start() {
    if [ "$(id -u)" -ne 0 ]; then
        echo "cluster.sh: the daemons need root" >&2
        return 3
    fi
    mkdir -p "$dir/munge" "$dir/state" "$dir/spool"
    chmod 700 "$dir/munge"
    dir="$(cd "$dir" && pwd)"
    local host ctld_port node_port cpus
    host="$(hostname -s)"
    ctld_port="$(free_port)" && node_port="$(free_port)" || {
        echo "cluster.sh: no free port" >&2
        return 1
    }
    cpus="$(nproc)"
    [ -f "$dir/munge/munge.key" ] || dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
    chmod 400 "$dir/munge/munge.key"
    cat >"$dir/slurm.conf" <<EOF
# A one-node test cluster written by tests/slurm/cluster.sh.
ClusterName=rayshade-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$node_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MailProg=/bin/true
ReturnToService=2
# Seconds from a job's SIGTERM to its SIGKILL.
KillWait=10
# Finished jobs stay visible to scontrol for five minutes.
MinJobAge=300
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
    export SLURM_CONF="$dir/slurm.conf"
    munged --force \
        --socket="$dir/munge/munge.socket" --key-file="$dir/munge/munge.key" \
        --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge/munged.log" \
        --seed-file="$dir/munge/munged.seed" || {
        echo "cluster.sh: munged did not start" >&2
        return 1
    }
    slurmctld -f "$SLURM_CONF" || {
        echo "cluster.sh: slurmctld did not start" >&2
        return 1
    }
    slurmd -f "$SLURM_CONF" -N "$host" || {
        echo "cluster.sh: slurmd did not start" >&2
        return 1
    }
    local state=""
    for _ in $(seq 150); do
        state="$(sinfo -h -N -o %T 2>/dev/null | head -1)"
        case "$state" in
        idle) break ;;
        # A node that restarted within SlurmdTimeout is kept down: resume it.
        down* | drain*) scontrol update nodename="$host" state=resume >/dev/null 2>&1 ;;
        esac
        sleep 0.2
    done
    if [ "$state" != idle ]; then
        echo "cluster.sh: the node is not idle after 30 s (state: ${state:-none})" >&2
        return 1
    fi
    echo "cluster.sh: cluster up (SLURM_CONF=$SLURM_CONF, node $host, $cpus CPUs)"
}

case "$action" in
start)
    if ! start; then
        status=$?
        show_logs
        stop
        exit "$status"
    fi
    ;;
stop) stop ;;
run)
    [ $# -ge 1 ] || usage
    trap stop EXIT
    if ! start; then
        status=$?
        show_logs
        exit "$status"
    fi
    "$@"
    ;;
*) usage ;;
esac

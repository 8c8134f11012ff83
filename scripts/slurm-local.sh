#!/usr/bin/env bash
# A private single-node Slurm for starsim's job-array tests (tests/cli/slurm_checks.py):
# munged, slurmctld and slurmd of Debian 12's slurm-wlm, started by hand (no systemd), with
# every file under one folder. Nothing in /etc is written: the daemons and the client commands
# read DIR/slurm.conf through SLURM_CONF, and munge uses its own key and socket in DIR/munge.
# A Slurm or munge already configured on the machine is left alone (the ports must be free).
#
#   bash scripts/slurm-local.sh install    install munge, slurmctld, slurmd, slurm-client (root;
#                                          the packages' services are kept from starting)
#   bash scripts/slurm-local.sh start DIR  start the three daemons; returns once the node is idle
#   bash scripts/slurm-local.sh stop DIR   stop exactly the daemons `start DIR` started
#   bash scripts/slurm-local.sh env DIR    print `export SLURM_CONF=...` for the client commands
#
# Needs root: slurmd runs jobs as their users and munged must own its key.
set -euo pipefail
cmd=${1:-}
dir=${2:-}

die() { echo "slurm-local: $*" >&2; exit 1; }

install_packages() {
  [[ $(id -u) == 0 ]] || die "install needs root"
  local made=""
  if [[ ! -e /usr/sbin/policy-rc.d ]]; then  # keeps the packages' postinst from starting daemons
    printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d
    chmod 755 /usr/sbin/policy-rc.d
    made=1
  fi
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
    munge slurmctld slurmd slurm-client >/dev/null || { [[ -n $made ]] && rm -f /usr/sbin/policy-rc.d; exit 1; }
  [[ -n $made ]] && rm -f /usr/sbin/policy-rc.d
  return 0
}

wait_for() {  # wait_for SECONDS COMMAND...: polls every 0.2 s
  local n=$(( $1 * 5 )); shift
  for ((i = 0; i < n; i++)); do "$@" >/dev/null 2>&1 && return 0; sleep 0.2; done
  return 1
}

start() {
  [[ -n $dir ]] || die "usage: slurm-local.sh start DIR"
  [[ $(id -u) == 0 ]] || die "a private Slurm needs root (slurmd starts jobs as their users)"
  for b in munged slurmctld slurmd sbatch; do
    command -v $b >/dev/null || [[ -x /usr/sbin/$b ]] || die "$b is not installed (bash scripts/slurm-local.sh install)"
  done
  mkdir -p "$dir"
  dir=$(cd "$dir" && pwd)
  [[ ! -s $dir/slurmctld.pid ]] || ! kill -0 "$(cat "$dir/slurmctld.pid")" 2>/dev/null \
    || die "$dir: a cluster started there is still running (stop it first)"
  mkdir -p "$dir"/{munge,state,spool,log}
  chmod 700 "$dir/munge"
  # munge: a key of our own, the daemon in the foreground (so $! is its pid) on our socket.
  [[ -s $dir/munge/munge.key ]] || dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
  chmod 400 "$dir/munge/munge.key"
  /usr/sbin/munged -F --force --key-file="$dir/munge/munge.key" --socket="$dir/munge/socket" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" --seed-file="$dir/munge/seed" \
    >"$dir/log/munged.out" 2>&1 &
  echo $! >"$dir/munged.pid"
  wait_for 10 test -S "$dir/munge/socket" || { stop; die "munged did not start: $(tail -1 "$dir/log/munged.log" 2>/dev/null)"; }

  local host node
  host=$(hostname -s)
  node=$(/usr/sbin/slurmd -C | head -1)   # "NodeName=HOST CPUs=.. Boards=.. RealMemory=.."
  cat >"$dir/slurm.conf" <<EOF
# Written by starsim's scripts/slurm-local.sh for a private test cluster.
ClusterName=starsim-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/socket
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
SchedulerParameters=batch_sched_delay=0
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
MinJobAge=600
KillWait=5
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
  export SLURM_CONF=$dir/slurm.conf
  # Foreground daemons (-D) in the background: $! is the daemon. -c: no state from an earlier run.
  /usr/sbin/slurmctld -D -c -i >"$dir/log/slurmctld.out" 2>&1 &
  echo $! >"$dir/ctld.pid"
  /usr/sbin/slurmd -D >"$dir/log/slurmd.out" 2>&1 &
  echo $! >"$dir/d.pid"
  if ! wait_for 60 bash -c 'sinfo -h -o %T | grep -qx idle'; then
    local why
    why=$(grep -h -i -m1 -E 'error|fatal' "$dir"/log/slurm*.log "$dir"/log/*.out 2>/dev/null | head -1)
    stop
    die "the node did not become idle within 60 s${why:+: $why} (logs in $dir/log)"
  fi
  echo "slurm-local: up in $dir: $(sinfo -h -o '%P %D nodes %C cpus(A/I/O/T) %T')"
}

stop() {
  [[ -n $dir ]] || die "usage: slurm-local.sh stop DIR"
  [[ -d $dir ]] || return 0
  set +e
  local f p
  if [[ -s $dir/ctld.pid ]] && kill -0 "$(cat "$dir/ctld.pid")" 2>/dev/null; then
    SLURM_CONF=$dir/slurm.conf scancel --quiet --user="$(id -un)" 2>/dev/null  # jobs first: their steps end
    for _ in $(seq 1 25); do [[ -z $(SLURM_CONF=$dir/slurm.conf squeue -h 2>/dev/null) ]] && break; sleep 0.2; done
  fi
  for f in d ctld munged; do  # slurmd, then slurmctld, then munged
    [[ -s $dir/$f.pid ]] || continue
    p=$(cat "$dir/$f.pid")
    kill "$p" 2>/dev/null
    for _ in $(seq 1 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.2; done
    kill -9 "$p" 2>/dev/null
    rm -f "$dir/$f.pid"
  done
  return 0
}

case "$cmd" in
  install) install_packages ;;
  start) start ;;
  stop) stop ;;
  env) [[ -n $dir ]] || die "usage: slurm-local.sh env DIR"; echo "export SLURM_CONF=$(cd "$dir" && pwd)/slurm.conf" ;;
  *) echo "usage: bash scripts/slurm-local.sh install | start DIR | stop DIR | env DIR" >&2; exit 2 ;;
esac

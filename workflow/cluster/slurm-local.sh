#!/usr/bin/env bash
# A real one-node SLURM on this machine, and the tiny test profile run through it.
#
#   bash workflow/cluster/slurm-local.sh [start|run|check|all]     (default: all; needs root)
#
#   start  installs Debian's slurm-wlm, slurmdbd, munge and mariadb-server, writes a one-node
#          slurm.conf for this machine's cores and memory, and starts munged, MariaDB,
#          slurmdbd, slurmctld and slurmd (no systemd needed). Accounting goes through
#          slurmdbd, so sacct lists every job.
#   run    runs config/test.yaml (+ workflow/cluster/slurm-test.yaml) with
#          `snakemake --executor slurm` into results/slurm-test: the README's cluster options,
#          timing jobs with --exclusive. The run is interrupted halfway (SIGINT to Snakemake
#          once 10 SLURM jobs finished) and resumed with the same command.
#   check  runs the same profile locally into results/slurm-local and compares: every SLURM
#          job in sacct, and the deterministic results (cameras, indicators, splits, and the
#          counters of every configuration both runs measured) equal.
#
# It installs system packages and starts daemons, so it is not part of the test suite; its
# entry point is `bash .ci/cluster`. On a real cluster none of the `start` part applies: see
# the README's "On a cluster".
set -euo pipefail

REPO="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$REPO"
HOST="$(hostname -s)"
CPUS="$(nproc)"
MEM_MB="$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 * 9 / 10 ))"
VENV="$REPO/.venv"
OUT_SLURM=results/slurm-test
OUT_LOCAL=results/slurm-local
LOG_DIR="$REPO/results/slurm-logs"
DB_PASS=bvhtune-local-only

log() { printf '[slurm-local] %s\n' "$*"; }

install_packages() {
    if command -v slurmctld >/dev/null && command -v slurmdbd >/dev/null && command -v munged >/dev/null \
        && command -v mariadbd >/dev/null; then
        log "slurm-wlm, slurmdbd, munge and mariadb-server are installed"
        return
    fi
    log "installing slurm-wlm, slurmdbd, munge, mariadb-server (apt-get)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm slurmdbd munge mariadb-server >/dev/null
}

start_munge() {
    if [ ! -s /etc/munge/munge.key ]; then
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
    chown munge:munge /etc/munge/munge.key && chmod 400 /etc/munge/munge.key
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge
    if ! pgrep -x munged >/dev/null; then
        runuser -u munge -- /usr/sbin/munged
    fi
    munge -n | unmunge >/dev/null
    log "munged runs"
}

start_mariadb() {
    mkdir -p /run/mysqld && chown mysql:mysql /run/mysqld
    if ! pgrep -x mariadbd >/dev/null; then
        runuser -u mysql -- mariadbd --user=mysql --skip-networking=0 --bind-address=127.0.0.1 \
            >/var/log/mariadb-slurm.log 2>&1 &
        for _ in $(seq 60); do mariadb -e 'select 1' >/dev/null 2>&1 && break; sleep 0.5; done
    fi
    mariadb -e "CREATE DATABASE IF NOT EXISTS slurm_acct_db;
        CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY '$DB_PASS';
        GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost'; FLUSH PRIVILEGES;"
    log "MariaDB runs (accounting database slurm_acct_db)"
}

write_configs() {
    mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
    cat >/etc/slurm/slurmdbd.conf <<EOF
AuthType=auth/munge
DbdHost=localhost
SlurmUser=root
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageUser=slurm
StoragePass=$DB_PASS
StorageLoc=slurm_acct_db
LogFile=/var/log/slurm/slurmdbd.log
PidFile=/run/slurmdbd.pid
EOF
    chmod 600 /etc/slurm/slurmdbd.conf
    cat >/etc/slurm/slurm.conf <<EOF
# one node: this machine, $CPUS cores, ${MEM_MB} MB (written by workflow/cluster/slurm-local.sh)
ClusterName=local
SlurmctldHost=$HOST
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/linux
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ReturnToService=2
NodeName=$HOST CPUs=$CPUS RealMemory=$MEM_MB State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
    log "wrote /etc/slurm/slurm.conf and slurmdbd.conf for $HOST ($CPUS cores, $MEM_MB MB)"
}

start_slurm() {
    if ! pgrep -x slurmdbd >/dev/null; then
        slurmdbd
        for _ in $(seq 60); do sacctmgr -n list cluster >/dev/null 2>&1 && break; sleep 0.5; done
    fi
    sacctmgr -i -Q add cluster local >/dev/null 2>&1 || true
    sacctmgr -i -Q add account bvhtune Cluster=local Description=bvhtune Organization=bvhtune >/dev/null 2>&1 || true
    sacctmgr -i -Q add user root Account=bvhtune DefaultAccount=bvhtune >/dev/null 2>&1 || true
    pgrep -x slurmctld >/dev/null || slurmctld
    pgrep -x slurmd >/dev/null || slurmd
    for _ in $(seq 60); do
        sinfo -h -o '%T' 2>/dev/null | grep -Eq '^(idle|mixed|allocated)' && break
        sleep 0.5
    done
    sinfo
    srun -N1 -n1 hostname >/dev/null
    log "slurmdbd, slurmctld and slurmd run; srun works"
}

ensure_plugin() {
    if [ ! -x "$VENV/bin/snakemake" ]; then
        python3 -m venv "$VENV" && "$VENV/bin/pip" install -q -e '.[test]'
    fi
    "$VENV/bin/pip" install -q 'snakemake-executor-plugin-slurm>=1.0'
}

# The README's cluster options, scaled to one node: every job a SLURM job, timing jobs on an
# exclusive node (the whole machine), one measuring job at a time.
slurm_snakemake() {
    "$VENV/bin/snakemake" --executor slurm --jobs 4 --cores "$CPUS" --resources timing=1 \
        --default-resources slurm_account=bvhtune slurm_partition=debug runtime=10 \
        --slurm-logdir "$LOG_DIR" --slurm-keep-successful-logs \
        --slurm-init-seconds-before-status-checks 5 \
        --configfile config/test.yaml workflow/cluster/slurm-test.yaml \
        --config results="$OUT_SLURM" "$@"
}

run_slurm() {
    ensure_plugin
    rm -rf "$OUT_SLURM" "$LOG_DIR"
    local since
    since="$(date +%Y-%m-%dT%H:%M:%S)"
    echo "$since" >/tmp/slurm-local-since
    log "run 1 of the test profile on SLURM, interrupted after 10 finished jobs"
    # job control on: a background job of a script ignores SIGINT otherwise, and Snakemake in
    # its own process group gets the interrupt as from Ctrl-C (it cancels its SLURM jobs)
    set -m
    slurm_snakemake >/tmp/slurm-local-run1.log 2>&1 &
    local pid=$!
    set +m
    while kill -0 "$pid" 2>/dev/null; do
        if [ "$(grep -c '^Finished jobid' /tmp/slurm-local-run1.log || true)" -ge 10 ]; then
            kill -INT -- "-$pid"
            break
        fi
        sleep 1
    done
    wait "$pid" || true
    squeue -h -o '%i %j %T' | sed 's/^/[slurm-local] still queued after the interrupt: /' || true
    local done_before
    done_before="$(grep -c '^Finished jobid' /tmp/slurm-local-run1.log || true)"
    log "interrupted with $done_before jobs finished; resuming with the same command"
    # what the interrupted run left: the resumed run must not remake any of it
    "$VENV/bin/python" workflow/cluster/compare_runs.py snapshot --results "$OUT_SLURM" --out /tmp/slurm-local-kept
    slurm_snakemake --rerun-incomplete >/tmp/slurm-local-run2.log 2>&1
    log "resumed run finished: $(grep -c '^Finished jobid' /tmp/slurm-local-run2.log || true) more jobs"
}

check() {
    log "the same profile locally into $OUT_LOCAL"
    rm -rf "$OUT_LOCAL"
    "$VENV/bin/snakemake" --cores "$CPUS" --configfile config/test.yaml \
        --config results="$OUT_LOCAL" >/tmp/slurm-local-local.log 2>&1
    "$VENV/bin/python" workflow/cluster/compare_runs.py --slurm "$OUT_SLURM" --local "$OUT_LOCAL" \
        --since "$(cat /tmp/slurm-local-since)" --run1-log /tmp/slurm-local-run1.log \
        --run2-log /tmp/slurm-local-run2.log --kept /tmp/slurm-local-kept
}

case "${1:-all}" in
    start) install_packages; start_munge; start_mariadb; write_configs; start_slurm ;;
    run) run_slurm ;;
    check) check ;;
    all) install_packages; start_munge; start_mariadb; write_configs; start_slurm; run_slurm; check ;;
    *) echo "usage: $0 [start|run|check|all]" >&2; exit 2 ;;
esac

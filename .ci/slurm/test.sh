#!/usr/bin/env bash
# The Slurm test: a real one-node Slurm cluster (munged, slurmctld, slurmd)
# on this machine runs docs/slurm/paper_panel.sbatch, as shipped, on a tiny
# experiment file (.ci/slurm/tiny.toml: 2 methods x 3 seeds = 6 jobs):
#
#   1. a single-machine run of the experiment (the reference);
#   2. the sbatch script as a 3-task job array (shards 0/3, 1/3, 2/3) whose
#      first task submits the dependent merge job; the merged records must
#      equal the reference's line for line in every field but the wall_
#      times (records.jsonl and records.csv);
#   3. the same into a fresh folder, with task 1 killed mid-run (scancel):
#      while it runs, a second copy of its shard and a merge are refused by
#      the folder locks naming the holder; after the kill the merge job
#      never starts (DependencyNeverSatisfied) and a merge by hand lists the
#      missing jobs; shard 1/3 is re-run with --resume as a Slurm job and
#      merged by a dependent job; the records must again equal the
#      reference's.
#
# Then the cluster is stopped. Needs root (it installs slurm-wlm and munge
# with apt-get if they are missing, and runs the daemons as root) and
# python3. The experiment binary is BIN (default
# target/debug/examples/experiment, built with cargo if missing). Takes
# about a minute on 2 cores. Usage: bash .ci/slurm/test.sh
set -euo pipefail

REPO="$(cd "$(dirname "$0")/../.." && pwd)"
CONFIG="$REPO/.ci/slurm/tiny.toml"
SBATCH_SCRIPT="$REPO/docs/slurm/paper_panel.sbatch"
BIN="${BIN:-$REPO/target/debug/examples/experiment}"
WORK="$(mktemp -d /tmp/plato-slurm.XXXXXX)"
TASKS=3
JOBS_PER_SHARD=2   # 6 jobs round-robin over 3 shards
ITERATIONS=5       # as in tiny.toml
T0=$SECONDS

log() { echo "[slurm-test +$((SECONDS - T0))s] $*"; }
fail() {
    echo "[slurm-test] FAILED: $*" >&2
    exit 1
}

# --- packages and binary ---------------------------------------------------
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null ||
    ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    log "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q --no-install-recommends slurm-wlm munge >"$WORK/apt.log" 2>&1 || {
        apt-get update -q >>"$WORK/apt.log" 2>&1
        apt-get install -y -q --no-install-recommends slurm-wlm munge >>"$WORK/apt.log" 2>&1
    } || { cat "$WORK/apt.log"; fail "apt-get install slurm-wlm munge"; }
fi
if [[ ! -x "$BIN" ]]; then
    log "building $BIN"
    (cd "$REPO" && cargo build --locked --example experiment)
fi

# --- the cluster -----------------------------------------------------------
HOST="$(hostname -s)"
CPUS="$(nproc)"
MEM_MB=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 * 9 / 10))
mkdir -p "$WORK/etc" "$WORK/state" "$WORK/spool" "$WORK/runs"
export SLURM_CONF="$WORK/etc/slurm.conf"
# Own ports and files, so that a real Slurm on the machine is not disturbed.
cat >"$SLURM_CONF" <<EOF
ClusterName=plato-ci
SlurmctldHost=$HOST
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
# No cgroups: processes are tracked through /proc.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
KillWait=2
MinJobAge=600
NodeName=$HOST CPUs=$CPUS RealMemory=$MEM_MB State=UNKNOWN
PartitionName=ci Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF

MUNGED_PID=""
CLUSTER_UP=""
# Stops slurmctld and slurmd (and their jobs) and waits until they are gone.
stop_cluster() {
    local pids=() f
    for f in "$WORK/slurmd.pid" "$WORK/slurmctld.pid"; do
        if [[ -s "$f" ]]; then pids+=("$(cat "$f")"); fi
    done
    if [[ -n "$CLUSTER_UP" ]]; then
        scancel --quiet --full --signal=KILL --user=root 2>/dev/null || true
        scontrol shutdown >/dev/null 2>&1 || kill "${pids[@]}" 2>/dev/null || true
        CLUSTER_UP=""
    fi
    for _ in $(seq 50); do
        kill -0 "${pids[@]}" 2>/dev/null || break
        sleep 0.2
    done
    kill -9 "${pids[@]}" 2>/dev/null || true
}
cleanup() {
    local rc=$?
    stop_cluster
    if [[ -n "$MUNGED_PID" ]]; then kill "$MUNGED_PID" 2>/dev/null || true; fi
    if [[ $rc -ne 0 ]]; then
        echo "[slurm-test] logs in $WORK:" >&2
        for f in "$WORK"/slurmctld.log "$WORK"/slurmd.log "$WORK"/runs/*.out; do
            [[ -f "$f" ]] && { echo "--- $f" >&2; tail -n 30 "$f" >&2; }
        done
    else
        rm -rf "$WORK"
    fi
    exit $rc
}
trap cleanup EXIT

if munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
    log "munged already running"
else
    mkdir -p /run/munge /var/lib/munge /var/log/munge
    chown munge:munge /run/munge /var/lib/munge /var/log/munge
    if [[ ! -s /etc/munge/munge.key ]]; then
        mungekey --create --keyfile=/etc/munge/munge.key
        chown munge:munge /etc/munge/munge.key
        chmod 0400 /etc/munge/munge.key
    fi
    runuser -u munge -- /usr/sbin/munged
    sleep 0.5
    MUNGED_PID="$(cat /run/munge/munged.pid 2>/dev/null || true)"
    munge -n </dev/null | unmunge >/dev/null || fail "munged does not answer"
    log "started munged (pid $MUNGED_PID)"
fi
slurmctld -c   # -c: a cold start, no state from earlier runs
slurmd
CLUSTER_UP=1
for _ in $(seq 100); do
    state="$(sinfo -h -n "$HOST" -o %T 2>/dev/null || true)"
    [[ "$state" == idle ]] && break
    sleep 0.3
done
[[ "$state" == idle ]] || fail "node $HOST is '$state', not idle"
log "cluster up: $(sbatch --version), $(munged --version 2>&1 | head -1); node $HOST, $CPUS CPUs, ${MEM_MB} MB, partition ci"
sinfo

# --- helpers ---------------------------------------------------------------
cd "$WORK/runs"   # sbatch's logs (slurm-*.out) go here

# Waits until no job is pending or running (at most $1 seconds).
wait_idle() {
    local limit=$1 start=$SECONDS
    while [[ -n "$(squeue -h -o %i)" ]]; do
        ((SECONDS - start < limit)) || { squeue; fail "jobs still queued after ${limit}s"; }
        sleep 0.5
    done
}

# The state of every job named $1 (one line each: id state reason), only
# those of array job $2 if given.
job_states() {
    scontrol -o show job 2>/dev/null | awk -v name="JobName=$1" -v array="${2:-}" '
        $0 ~ name" " && (array == "" || $0 ~ "ArrayJobId="array" ") {
            id = ""; st = ""; rs = ""
            for (i = 1; i <= NF; i++) {
                if ($i ~ /^JobId=/) id = substr($i, 7)
                if ($i ~ /^JobState=/) st = substr($i, 10)
                if ($i ~ /^Reason=/) rs = substr($i, 8)
            }
            print "job " id ": " st " (reason " rs ")"
        }'
}

# Fails unless every job named $1 is COMPLETED (and there are $2 of them).
expect_completed() {
    local states
    states="$(job_states "$1")"
    echo "$states" | sed 's/^/    /'
    [[ "$(echo "$states" | grep -c ': COMPLETED ')" == "$2" ]] ||
        fail "expected $2 COMPLETED jobs named $1"
}

# Fails unless two records folders hold the same records, in the same order,
# in every field but the wall_ times (records.jsonl and records.csv).
same_records() {
    python3 - "$1" "$2" <<'EOF'
import csv, json, sys
a, b = sys.argv[1], sys.argv[2]
def jsonl(d):
    out = []
    for line in open(f"{d}/records.jsonl"):
        r = json.loads(line)
        out.append({k: v for k, v in r.items() if not k.startswith("wall_")})
    return out
def table(d):
    rows = list(csv.reader(open(f"{d}/records.csv")))
    keep = [i for i, h in enumerate(rows[0]) if not h.startswith("wall_")]
    return [[r[i] for i in keep] for r in rows]
ra, rb = jsonl(a), jsonl(b)
assert len(ra) == len(rb), f"{len(ra)} records vs {len(rb)}"
for i, (x, y) in enumerate(zip(ra, rb)):
    assert x == y, f"record {i} differs:\n{x}\n{y}"
assert table(a) == table(b), "records.csv differs"
jobs = {(r["method"], r["seed"]) for r in ra}
print(f"    {len(ra)} records of {len(jobs)} jobs: equal to the single-machine run's "
      "in every field but wall_*, same order; records.csv too")
EOF
}

submit_array() { # $1: output folder
    CONFIG="$CONFIG" EXTRA="--out $1" BIN="$BIN" sbatch --parsable \
        --array=0-$((TASKS - 1)) --cpus-per-task=1 --mem=256M --time=00:10:00 \
        --output="slurm-%x-%A_%a.out" "$SBATCH_SCRIPT"
}

lines() { if [[ -f "$1" ]]; then wc -l <"$1"; else echo 0; fi; }

# --- 1. the reference ------------------------------------------------------
log "1. single-machine run (reference)"
RAYON_NUM_THREADS="$CPUS" "$BIN" --config "$CONFIG" --out "$WORK/single" >"$WORK/single.log"
grep -E "^(slurm_ci|wall time)" "$WORK/single.log" | sed 's/^/    /'

# --- 2. array + dependent merge --------------------------------------------
log "2. sbatch $SBATCH_SCRIPT as a $TASKS-task array + dependent merge"
ARRAY="$(submit_array "$WORK/array")"
log "   submitted array job $ARRAY"
sleep 1
squeue -o "%.12i %.20j %.8T %.20r" | sed 's/^/    /'
wait_idle 120
expect_completed plato-panel "$TASKS"
expect_completed plato-panel-merge 1
grep -h "merged the shards" slurm-plato-panel-merge-*.out | sed 's/^/    /'
same_records "$WORK/single" "$WORK/array"
[[ -f "$WORK/array/summary.md" && -f "$WORK/array/mttf.svg" ]] ||
    fail "the merge job wrote no summary.md / mttf.svg"

# --- 3. a task killed mid-run, resumed -------------------------------------
log "3. the same array into a fresh folder; task 1 killed mid-run"
OUT="$WORK/killed"
KILLED_SHARD="records.shard-1-of-$TASKS.jsonl"
ARRAY2="$(submit_array "$OUT")"
log "   submitted array job $ARRAY2"
full=$((JOBS_PER_SHARD * ITERATIONS))
start=$SECONDS
until (($(lines "$OUT/$KILLED_SHARD") >= 1)); do
    ((SECONDS - start < 60)) || fail "task 1 wrote no record in 60 s"
    sleep 0.05
done
# While task 1 runs: the same shard again, and a merge, are refused.
if "$BIN" --config "$CONFIG" --out "$OUT" --shard "1/$TASKS" >"$WORK/again.log" 2>&1; then
    fail "a second copy of shard 1/$TASKS was not refused"
fi
grep -q "in use by a shard 1/$TASKS (pid" "$WORK/again.log" ||
    { cat "$WORK/again.log"; fail "the refusal does not name the holder"; }
sed 's/^/    refused: /' "$WORK/again.log"
if "$BIN" --config "$CONFIG" --out "$OUT" --merge >"$WORK/merge-busy.log" 2>&1; then
    fail "a merge while shards run was not refused"
fi
grep -q "the shards of a sweep" "$WORK/merge-busy.log" ||
    { cat "$WORK/merge-busy.log"; fail "the merge's refusal does not name the shards"; }
sed 's/^/    refused: /' "$WORK/merge-busy.log"
scancel --signal=KILL --full "${ARRAY2}_1"
have="$(lines "$OUT/$KILLED_SHARD")"
log "   scancel ${ARRAY2}_1 with $have of $full records of shard 1/$TASKS written"
((have < full)) || fail "task 1 finished before it was killed (have $have of $full records)"
# The other tasks finish; the merge job waits on a dependency that can no
# longer be satisfied.
start=$SECONDS
until job_states plato-panel-merge | grep -q DependencyNeverSatisfied; do
    ((SECONDS - start < 120)) || { job_states plato-panel-merge; fail "merge job not blocked"; }
    sleep 0.5
done
job_states plato-panel "$ARRAY2" | sed 's/^/    /'
MERGE2="$(job_states plato-panel-merge | awk '/DependencyNeverSatisfied/ {print $2}' | tr -d :)"
log "   merge job $MERGE2 is PENDING (DependencyNeverSatisfied): scancel it"
scancel "$MERGE2"
wait_idle 120
if "$BIN" --config "$CONFIG" --out "$OUT" --merge >"$WORK/merge-early.log" 2>&1; then
    fail "merging with a killed shard succeeded"
fi
grep -o "[0-9]* of 6 jobs missing or incomplete[^;]*" "$WORK/merge-early.log" |
    sed 's/^/    merge by hand: /'
log "   re-run shard 1/$TASKS with --resume, then merge (dependent job)"
RESUME="$(sbatch --parsable --job-name=plato-resume --cpus-per-task=1 --mem=256M \
    --output="slurm-%x-%j.out" \
    --wrap="$(printf '%q ' "$BIN" --config "$CONFIG" --out "$OUT" --resume --shard "1/$TASKS")")"
sbatch --parsable --job-name=plato-merge-again --dependency="afterok:$RESUME" \
    --cpus-per-task=1 --mem=256M --output="slurm-%x-%j.out" \
    --wrap="$(printf '%q ' "$BIN" --config "$CONFIG" --out "$OUT" --merge)" >/dev/null
wait_idle 120
expect_completed plato-resume 1
expect_completed plato-merge-again 1
grep -h "^resumed" slurm-plato-resume-*.out | sed 's/^/    /'
same_records "$WORK/single" "$OUT"

log "stopping the cluster"
stop_cluster
log "Slurm test passed in $((SECONDS - T0)) s"

#!/bin/bash
# One paper panel (default: Fig. 3e, forest_camera at paper scale: 10 methods
# x 10 seeds = 100 jobs), or any experiment file, as a Slurm job array of
# shards, followed by a dependent merge job that writes records.jsonl,
# summary.md and the plots.
#
# Usage, from the repository root on a file system every node shares:
#
#   cargo build --release --example experiment        # once, before submitting
#   sbatch docs/slurm/paper_panel.sbatch               # Fig. 3e
#   PRESET=canyon_laser sbatch docs/slurm/paper_panel.sbatch
#   PRESET=forest_camera EXTRA="--first-seed 1000" sbatch docs/slurm/paper_panel.sbatch
#                                                      # tuning seeds 1000..1009, into
#                                                      # results/forest_camera_paper_seeds1000
#   CONFIG=my_experiment.toml sbatch docs/slurm/paper_panel.sbatch
#                                                      # an experiment file instead of a
#                                                      # preset (its `output`, or --out in EXTRA)
#
# PRESET runs a preset at paper scale (--preset P --paper); CONFIG (an
# experiment file, relative to the submission directory or absolute) wins
# over PRESET when set. EXTRA is passed to every task and to the merge.
# Command-line options of sbatch override the #SBATCH lines below, e.g.
# `sbatch --array=0-3 --cpus-per-task=1 ...` (.ci/slurm/test.sh does so).
#
# Each array task runs shard K/N of the jobs, with K = SLURM_ARRAY_TASK_ID -
# SLURM_ARRAY_TASK_MIN and N = SLURM_ARRAY_TASK_COUNT read by the program
# itself (no --shard needed; keep the array contiguous: no ":step", no gaps).
# Tasks always pass --resume, so a requeued or re-submitted task continues
# its shard instead of starting over. The first task submits the merge job
# with --dependency=afterok on the whole array: it runs once every shard has
# succeeded (a requeued first task may submit it twice: merging is
# repeatable, the second one rewrites the same files). If a task failed or
# was cancelled, the merge never starts: it stays PENDING with reason
# DependencyNeverSatisfied (or is cancelled, where slurm.conf has
# SchedulerParameters=kill_invalid_depend); scancel it, re-run that shard
# with an explicit --shard (a one-task array would see N = 1), then merge,
# e.g. for task 7 of 0-19 (.ci/slurm/test.sh does exactly this, as Slurm
# jobs):
#
#   target/release/examples/experiment --preset forest_camera --paper --resume --shard 7/20
#   target/release/examples/experiment --preset forest_camera --paper --merge
#
# Two runs on one output folder never mix: the tasks of the array hold the
# folder's lock shared and their shard's lock exclusively, the merge holds
# it exclusively; a second copy of a shard, or a merge while a shard runs,
# stops at once with an error naming the holder (pid, host, start time,
# command line). See docs/cluster.md.
#
# The merge job inherits this task's environment (SLURM_ARRAY_TASK_ID
# included); --merge ignores the Slurm array variables, so that is harmless.
# See docs/cluster.md for other schedulers (GNU parallel, Kubernetes).
#
#SBATCH --job-name=plato-panel
#SBATCH --array=0-19
#SBATCH --cpus-per-task=4
#SBATCH --mem=4G
#SBATCH --time=24:00:00
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=slurm-%x-%A_%a.out

set -euo pipefail

PRESET="${PRESET:-forest_camera}"
CONFIG="${CONFIG:-}"
EXTRA="${EXTRA:-}"
if [[ -n "$CONFIG" ]]; then
    WHAT=(--config "$CONFIG")
else
    WHAT=(--preset "$PRESET" --paper)
fi
BIN="${BIN:-${CARGO_TARGET_DIR:-target}/release/examples/experiment}"
if [[ ! -x "$BIN" ]]; then
    echo "error: $BIN not found: run 'cargo build --release --example experiment' first" >&2
    exit 2
fi
# The jobs of a shard run in parallel on the task's CPUs.
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"

if [[ "${SLURM_ARRAY_TASK_ID:-}" == "${SLURM_ARRAY_TASK_MIN:-0}" ]]; then
    # The merge's command line, each word quoted for the shell of --wrap.
    MERGE="$(printf '%q ' "$BIN" "${WHAT[@]}") $EXTRA --merge"
    sbatch --dependency="afterok:${SLURM_ARRAY_JOB_ID}" \
        --job-name="${SLURM_JOB_NAME:-plato-panel}-merge" \
        --cpus-per-task=1 --mem=2G --time=00:30:00 \
        --output="slurm-%x-%j.out" \
        --wrap="$MERGE"
fi

# shellcheck disable=SC2086 # EXTRA is a list of flags
exec "$BIN" "${WHAT[@]}" $EXTRA --resume

#!/usr/bin/env bash
# One shard of an evdevs study per Slurm array task (docs/STUDIES.md, "Slurm").
#
# Submit it with deploy/slurm/submit.sh, which also queues the merge:
#   deploy/slurm/submit.sh STUDY.ron N [RESULTS_DIR]
# or by hand, an array of N tasks numbered from 0:
#   sbatch --array=0-$((N-1)) deploy/slurm/sweep.sbatch STUDY.ron [RESULTS_DIR [N]]
#
# Task K (K = 0 … N-1) runs shard K+1/N, the points whose index is K mod N, into
# RESULTS_DIR/part-K.csv (default RESULTS_DIR = results, relative to the submission directory).
# N is the third argument, or else the array's size (then K = the task id minus the array's first
# id). With N given, the task ids are the shard indices, so some shards can be run again alone:
#   sbatch --array=3,5 deploy/slurm/sweep.sbatch STUDY.ron results 8
# --resume makes a requeued task (preempted, node failure, `scontrol requeue`) continue its part
# instead of starting it again. Set EVDEVS to the binary if `evdevs` is not on the nodes' PATH
# (sbatch passes the environment on). The threads per task are the CPUs Slurm gives it.
#SBATCH --job-name=evdevs-sweep
#SBATCH --cpus-per-task=2
#SBATCH --mem-per-cpu=512M
#SBATCH --time=01:00:00
#SBATCH --requeue
#SBATCH --open-mode=append
set -euo pipefail

usage="usage: sbatch --array=0-N-1 sweep.sbatch STUDY.ron [RESULTS_DIR [N]]"
study=${1:?$usage}
results=${2:-results}
shards=${3:-}
evdevs=${EVDEVS:-evdevs}

if [[ -z ${SLURM_ARRAY_TASK_ID:-} || -z ${SLURM_ARRAY_TASK_COUNT:-} ]]; then
    echo "sweep.sbatch: not an array task; submit with --array=0-N-1 (or deploy/slurm/submit.sh)" >&2
    exit 2
fi
# The shard is a pure function of (index, count).
if [[ -n $shards ]]; then
    if [[ ! $shards =~ ^[1-9][0-9]*$ ]]; then
        echo "sweep.sbatch: N must be a positive integer, not '$shards'" >&2
        exit 2
    fi
    index=$SLURM_ARRAY_TASK_ID
    count=$shards
    hint="the task ids must be shard indices 0 … $((count - 1))"
else
    # From the array: any first id, but no stride (--array=0-9:2) or list (--array=1,4).
    index=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
    count=$SLURM_ARRAY_TASK_COUNT
    if ((${SLURM_ARRAY_TASK_STEP:-1} != 1)); then
        index=-1
    fi
    hint="submit the array as --array=0-$((count - 1)) (a range, no stride, no list), or give N"
fi
if ((index < 0 || index >= count)); then
    echo "sweep.sbatch: task ${SLURM_ARRAY_TASK_ID} of ${count} shards: $hint" >&2
    exit 2
fi

mkdir -p "$results"
echo "sweep.sbatch: job ${SLURM_ARRAY_JOB_ID:-?}_${SLURM_ARRAY_TASK_ID} shard $((index + 1))/${count}" \
    "on ${SLURMD_NODENAME:-$HOSTNAME} (restart ${SLURM_RESTART_COUNT:-0})" >&2
exec "$evdevs" sweep "$study" \
    --out "$results/part-${index}.csv" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --shard "$((index + 1))/${count}" \
    --resume

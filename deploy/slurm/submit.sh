#!/usr/bin/env bash
# Submits a study as a Slurm job array of N shards and a merge job that runs once every shard has
# succeeded (docs/STUDIES.md, "Slurm").
#
#   deploy/slurm/submit.sh STUDY.ron N [RESULTS_DIR]      e.g. submit.sh models/studies/bolt_lhs.ron 8
#
# Parts go to RESULTS_DIR/part-K.csv (K = 0 … N-1, default RESULTS_DIR = results), the merged
# table to RESULTS_DIR/all.csv, logs to RESULTS_DIR/logs/. Paths are relative to the directory you
# submit from, which must be on a file system the nodes share. Partition, account, time limit and
# so on come from sbatch's own environment variables (SBATCH_PARTITION, SBATCH_ACCOUNT,
# SBATCH_TIMELIMIT, …) or from the #SBATCH lines of sweep.sbatch and merge.sbatch. EVDEVS names
# the binary if `evdevs` is not on the nodes' PATH. Prints the two job ids.
set -euo pipefail

usage="usage: $0 STUDY.ron N [RESULTS_DIR]"
study=${1:?$usage}
n=${2:?$usage}
results=${3:-results}
here=$(cd "$(dirname "$0")" && pwd)

if [[ ! -f $study ]]; then
    echo "submit.sh: no study file $study" >&2
    exit 2
fi
if [[ ! $n =~ ^[1-9][0-9]*$ ]]; then
    echo "submit.sh: N must be a positive integer, not '$n'" >&2
    exit 2
fi

mkdir -p "$results/logs"
# --parsable prints "jobid" or "jobid;cluster".
array_id=$(sbatch --parsable --array="0-$((n - 1))" \
    --output="$results/logs/sweep-%A_%a.out" \
    "$here/sweep.sbatch" "$study" "$results" "$n")
array_id=${array_id%%;*}
merge_id=$(sbatch --parsable --dependency="afterok:$array_id" --kill-on-invalid-dep=yes \
    --output="$results/logs/merge-%j.out" \
    "$here/merge.sbatch" "$study" "$n" "$results")
merge_id=${merge_id%%;*}

echo "array_job=$array_id tasks=$n merge_job=$merge_id results=$results/all.csv"

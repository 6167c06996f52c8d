#!/usr/bin/env bash
# Merges the N parts of a sharded study (deploy/slurm/sweep.sbatch) into RESULTS_DIR/all.csv.
# Queued by deploy/slurm/submit.sh after the array (--dependency=afterok:ARRAY_ID); by hand:
#   sbatch deploy/slurm/merge.sbatch STUDY.ron N [RESULTS_DIR]
# The parts are named one by one (part-0.csv … part-(N-1).csv), not globbed, so a missing part is
# an error naming it and a stale part of an earlier, larger array is not taken in. With --study,
# `evdevs sweep merge` checks that every point of the study appears exactly once.
#SBATCH --job-name=evdevs-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=1G
#SBATCH --time=00:20:00
set -euo pipefail

study=${1:?usage: sbatch merge.sbatch STUDY.ron N [RESULTS_DIR]}
n=${2:?usage: sbatch merge.sbatch STUDY.ron N [RESULTS_DIR]}
results=${3:-results}
evdevs=${EVDEVS:-evdevs}

parts=()
for ((i = 0; i < n; i++)); do
    parts+=("$results/part-$i.csv")
done
exec "$evdevs" sweep merge "${parts[@]}" --out "$results/all.csv" --study "$study"

#!/usr/bin/env bash
# A Slurm array job: one task per line "PROGRAM MACHINE" of the job list JOBS, each
# compensate-one.sh into OUT; collect.py OUT afterwards gathers the summaries. For example:
#   find programs -name '*.nc' | while read -r p; do for m in ab-table bc-table; do echo "$p $m"; done; done > jobs.txt
#   id=$(sbatch --parsable --array=1-$(wc -l < jobs.txt)%50 --export=ALL,JOBS=jobs.txt,OUT=out compensate-array.sbatch)
#   sbatch --dependency=afterany:$id --wrap "python3 examples/batch/collect.py out"
# Paths without spaces (one line, two fields); the task's exit code is ndcomp's.
#SBATCH --job-name=ndcomp
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
: "${JOBS:?the job list}" "${OUT:?the output folder}"
read -r program machine < <(sed -n "${SLURM_ARRAY_TASK_ID}p" "$JOBS")
export NDCOMP_THREADS=${SLURM_CPUS_PER_TASK:-1}
exec "${SLURM_SUBMIT_DIR:-.}/examples/batch/compensate-one.sh" "$program" "$machine" "$OUT"

#!/usr/bin/env bash
# One array task = one line of a `cubedagger sweep --emit-jobs` list:
#
#   cubedagger sweep --preset full --out "$PWD/study" --emit-jobs jobs.txt
#   sbatch --array=1-$(wc -l < jobs.txt) scripts/cluster/study.sbatch jobs.txt
#
# Submit from the repository's top folder (or export CUBEDAGGER_CLUSTER_SCRIPTS=<this folder>):
# Slurm runs a copy of this file, so it finds run-job.sh through that variable or the submit
# directory. The study directory must be one that every node sees (a shared file system), or give
# each node its own and merge them with scripts/cluster/merge-studies.sh. Each task claims its run
# (a task whose run is finished or held by another task exits 0 at once), so the same list may be
# submitted again after an interruption, or twice at once, without duplicating a run.
#SBATCH --job-name=cubedagger-study
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --output=cubedagger-study-%A_%a.out
set -euo pipefail
jobs_file=${1:?usage: sbatch --array=1-N study.sbatch JOBS_FILE}
: "${SLURM_ARRAY_TASK_ID:?submit as an array: sbatch --array=1-\$(wc -l < $jobs_file) ...}"
scripts=${CUBEDAGGER_CLUSTER_SCRIPTS:-${SLURM_SUBMIT_DIR:-.}/scripts/cluster}
[ -x "$scripts/run-job.sh" ] || {
  echo "study.sbatch: error: $scripts/run-job.sh not found; submit from the repository's top" \
    "folder or export CUBEDAGGER_CLUSTER_SCRIPTS=<repository>/scripts/cluster" >&2
  exit 2
}
exec "$scripts/run-job.sh" --index "$SLURM_ARRAY_TASK_ID" "$jobs_file"

#!/bin/bash
# A motus sweep as a Slurm job array: one array task per shard, all writing into one
# output folder on a shared file system; a last job merges the shards' cases into the
# summary a single run writes.
#
#   sbatch --array=0-7 docs/slurm-batch.sh examples/batch/reach-ansur200.toml out/ansur200
#   sbatch --dependency=afterok:JOBID --wrap \
#       "motus batch merge examples/batch/reach-ansur200.toml -o out/ansur200"
#
# motus reads the shard from SLURM_ARRAY_TASK_ID (less SLURM_ARRAY_TASK_MIN) and
# SLURM_ARRAY_TASK_COUNT, so the array's range sets the number of shards. A shard that
# was killed (time limit, preemption) finishes when resubmitted with the same index:
# finished cases are skipped (`sbatch --array=3 ...`).
#SBATCH --job-name=motus-batch
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --output=motus-batch-%A_%a.log
set -euo pipefail
SWEEP=${1:?usage: sbatch --array=0-N docs/slurm-batch.sh SWEEP.toml OUT}
OUT=${2:?usage: sbatch --array=0-N docs/slurm-batch.sh SWEEP.toml OUT}
# The ANSUR II folder, for sweeps that sample or name surveyed subjects.
export MOTUS_ANSUR2_DIR=${MOTUS_ANSUR2_DIR:-$HOME/ansur2}
srun motus batch "$SWEEP" --output "$OUT" --threads "${SLURM_CPUS_PER_TASK:-0}" --quiet

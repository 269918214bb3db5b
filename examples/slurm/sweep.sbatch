#!/bin/bash
# One part of a sweep per task of a job array. The sweep's arguments follow the script:
#   sbatch --array=1-16 --wait sweep.sbatch frequency-amplitude --steps 601
#   stickslip merge parts/p* --out sweep
# Each task writes parts/pI, the I-th of N parts (N: the array's size), in the folder sbatch
# was called from (a shared filesystem); the merge joins them into the one-process sweep.
#SBATCH --job-name=sweep
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=parts/slurm-%A_%a.out
set -euo pipefail
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
stickslip sweep "$@" \
    --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" --out "parts/p$SLURM_ARRAY_TASK_ID"

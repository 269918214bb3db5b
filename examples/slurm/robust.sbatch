#!/bin/bash
# A whole robust run on N nodes: the optimiser on the first, each generation's designs cut
# into parts by GNU parallel, one job step (srun) per part on the allocation's nodes. The run's
# options follow the script:
#   sbatch --nodes=8 --wait robust.sbatch --uncertainty u.toml --population 400 \
#       --generations 200 --out robust
# A step that hangs is ended after 10 minutes and the generation run again, twice at most;
# then the run stops with a checkpoint (sbatch again with --resume added).
#SBATCH --job-name=robust
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=robust-%j.out
set -euo pipefail
export RAYON_NUM_THREADS=$SLURM_CPUS_PER_TASK
stickslip optimize --robust "$@" --evaluator-timeout 600s --evaluator-retries 2 \
    --evaluator "parallel --pipe -k -N 400 -j $SLURM_NTASKS srun --exact --quiet -N1 -n1 -c $SLURM_CPUS_PER_TASK stickslip evaluate"

#!/bin/bash
# zerobot sweep `warmup`, submission 1: one array task per cell of /work/main/docs/results/warmup/sweep/slurm/job-1.cells.
#SBATCH --job-name=zerobot-warmup
#SBATCH --array=0-0%1
#SBATCH --cpus-per-task=2
#SBATCH --ntasks=1
#SBATCH --time=37
#SBATCH --output=/work/main/docs/results/warmup/sweep/slurm/job-1-%a.out
set -euo pipefail
cell=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" '/work/main/docs/results/warmup/sweep/slurm/job-1.cells')
mkdir -p '/work/main/docs/results/warmup/sweep'/"$cell"
export RAYON_NUM_THREADS=2
exec '/work/main/runs/pinned/zerobot-6daea83' sweep run-one '/work/main/docs/results/warmup/sweep' --cell "$cell" --threads 2 >> '/work/main/docs/results/warmup/sweep'/"$cell"/log.txt 2>&1

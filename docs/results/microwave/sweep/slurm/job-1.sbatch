#!/bin/bash
# zerobot sweep `microwave`, submission 1: one array task per cell of /work/main/docs/results/microwave/sweep/slurm/job-1.cells.
#SBATCH --job-name=zerobot-microwave
#SBATCH --array=0-0%1
#SBATCH --cpus-per-task=2
#SBATCH --ntasks=1
#SBATCH --time=37
#SBATCH --output=/work/main/docs/results/microwave/sweep/slurm/job-1-%a.out
set -euo pipefail
cell=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" '/work/main/docs/results/microwave/sweep/slurm/job-1.cells')
mkdir -p '/work/main/docs/results/microwave/sweep'/"$cell"
export RAYON_NUM_THREADS=2
exec '/work/main/runs/pinned/zerobot-017d456' sweep run-one '/work/main/docs/results/microwave/sweep' --cell "$cell" --threads 2 >> '/work/main/docs/results/microwave/sweep'/"$cell"/log.txt 2>&1

#!/bin/bash
# zerobot sweep `action_space`, submission 4: one array task per cell of /work/main/docs/results/action_space/sweep/slurm/job-4.cells.
#SBATCH --job-name=zerobot-action_space
#SBATCH --array=0-0%1
#SBATCH --cpus-per-task=2
#SBATCH --ntasks=1
#SBATCH --time=37
#SBATCH --output=/work/main/docs/results/action_space/sweep/slurm/job-4-%a.out
set -euo pipefail
cell=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" '/work/main/docs/results/action_space/sweep/slurm/job-4.cells')
mkdir -p '/work/main/docs/results/action_space/sweep'/"$cell"
export RAYON_NUM_THREADS=2
exec '/work/main/runs/pinned/zerobot-5e5955f' sweep run-one '/work/main/docs/results/action_space/sweep' --cell "$cell" --threads 2 >> '/work/main/docs/results/action_space/sweep'/"$cell"/log.txt 2>&1

#!/bin/bash
# zerobot sweep `grasp_ppo`, submission 0: one array task per cell of /work/main/docs/results/grasp_ppo/sweep/slurm/job-0.cells.
#SBATCH --job-name=zerobot-grasp_ppo
#SBATCH --array=0-24%1
#SBATCH --cpus-per-task=2
#SBATCH --ntasks=1
#SBATCH --time=37
#SBATCH --output=/work/main/docs/results/grasp_ppo/sweep/slurm/job-0-%a.out
set -euo pipefail
cell=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" '/work/main/docs/results/grasp_ppo/sweep/slurm/job-0.cells')
mkdir -p '/work/main/docs/results/grasp_ppo/sweep'/"$cell"
export RAYON_NUM_THREADS=2
exec '/work/main/runs/pinned/zerobot-065f82d' sweep run-one '/work/main/docs/results/grasp_ppo/sweep' --cell "$cell" --threads 2 >> '/work/main/docs/results/grasp_ppo/sweep'/"$cell"/log.txt 2>&1

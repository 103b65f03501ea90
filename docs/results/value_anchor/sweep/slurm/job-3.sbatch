#!/bin/bash
# zerobot sweep `value_anchor`, submission 3: one array task per cell of /work/main/docs/results/value_anchor/sweep/slurm/job-3.cells.
#SBATCH --job-name=zerobot-value_anchor
#SBATCH --array=0-19%1
#SBATCH --cpus-per-task=2
#SBATCH --ntasks=1
#SBATCH --time=37
#SBATCH --output=/work/main/docs/results/value_anchor/sweep/slurm/job-3-%a.out
set -euo pipefail
cell=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" '/work/main/docs/results/value_anchor/sweep/slurm/job-3.cells')
mkdir -p '/work/main/docs/results/value_anchor/sweep'/"$cell"
export RAYON_NUM_THREADS=2
exec '/work/main/runs/pinned/zerobot-4e51b49' sweep run-one '/work/main/docs/results/value_anchor/sweep' --cell "$cell" --threads 2 >> '/work/main/docs/results/value_anchor/sweep'/"$cell"/log.txt 2>&1

#!/usr/bin/env bash
# Two binaries' training iterations side by side: for each task, a short `zerobot train` (seed 0,
# no final evaluation) with binary A, then with binary B, and per side the wall clock of the
# iterations, the rollout per iteration and the valid contact candidates of every iteration
# (equal lists: the same trajectories). Run it on an idle machine (or as a Slurm job with the
# node to itself); time nothing across machines.
#
#   scripts/ab_iterations.sh ITERATIONS BIN_A BIN_B TASK...
#   scripts/ab_iterations.sh 15 /tmp/zerobot-before target/release/zerobot pull_from_shelf slide_bowl
#
# Runs go to runs/ab/TASK-A and runs/ab/TASK-B (replaced), each side's plan and assets to
# runs/ab/TASK-A.build and runs/ab/TASK-B.build, built afresh: two binaries that differ in what
# they build but share a cache key (the shared build/TASK) would otherwise train on the same assets.
set -euo pipefail
[ $# -ge 4 ] || { sed -n 2,13p "$0" >&2; exit 2; }
iterations=$1
# The binaries as given from the caller's directory, before the script moves to the repository.
bin_a=$(realpath "$2")
bin_b=$(realpath "$3")
shift 3
cd "$(dirname "$0")/.."
for task in "$@"; do
  for side in A B; do
    bin=$bin_a
    [ "$side" = B ] && bin=$bin_b
    out=runs/ab/$task-$side
    rm -rf "$out" "$out.build"
    "$bin" train "tasks/$task.yaml" --seed 0 --max-iterations "$iterations" --eval-episodes 0 \
      --build-dir "$out.build" -o "$out" -q >/dev/null
    awk -F, -v task="$task" -v side="$side" '
      NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i }
      NR > 1 { wall = $(col["wall_s"]); rollout += $(col["rollout_s"]); valid = valid " " $(col["candidates_valid"]); n++ }
      END { printf "%s %s: %d iterations in %.1f s, rollout %.3f s per iteration, valid candidates:%s\n", task, side, n, wall, rollout / n, valid }
    ' "$out/metrics.csv"
  done
done

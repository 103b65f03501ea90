#!/usr/bin/env bash
# Trains tasks over seeds and prints, per run, the wall-clock time at which the stopping rule's
# success rate first passed the task's threshold (the confirmation's under the default
# `confirmed` rule; "-" when it did not within the budget), the iterations, and the final
# evaluation. The benchmark behind docs/benchmarks.md's "seven tasks × five seeds" table.
#
#   scripts/train_sweep.sh [TASK.yaml ...]        (default: every task in tasks/)
#   SEEDS="0 1 2 3 4" TIME_LIMIT=400 EVAL_ENVS=256 EVAL_EPISODES=10 STOPPING=confirmed \
#     EPISODE_END=success|horizon \
#     OUT=runs/sweep VARIANT=zerobot BIN=./target/release/zerobot scripts/train_sweep.sh
#
# Run it on an otherwise idle machine: the times are wall-clock. Needs a release build
# (`cargo build --release`). NO_ASSETS=1 skips the real2sim stage (`train --no-assets`).
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${SEEDS:-"0 1 2 3 4"}
limit=${TIME_LIMIT:-400}
eval_episodes=${EVAL_EPISODES:-10}
eval_envs=${EVAL_ENVS:-256}
out=${OUT:-runs/sweep}
bin=${BIN:-./target/release/zerobot}
tasks=("$@")
[ ${#tasks[@]} -gt 0 ] || tasks=(tasks/*.yaml)
mkdir -p "$out"
for task in "${tasks[@]}"; do
  name=$(basename "$task" .yaml)
  flags=(--variant "${VARIANT:-zerobot}")
  [ -n "${NO_ASSETS:-}" ] && flags+=(--no-assets)
  [ -n "${STOPPING:-}" ] && flags+=(--stopping "$STOPPING")
  [ -n "${EPISODE_END:-}" ] && flags+=(--episode-end "$EPISODE_END")
  [ "$eval_episodes" -gt 0 ] && flags+=(--eval-envs "$eval_envs")
  for seed in $seeds; do
    run="$out/$name-s$seed"
    if [ -f "$run/eval.json" ]; then continue; fi
    rm -rf "$run"
    "$bin" train "$task" "${flags[@]}" --seed "$seed" --time-limit "$limit" \
      --eval-episodes "$eval_episodes" -o "$run" > "$run.log" 2>&1 || echo "$run failed (see $run.log)"
  done
done
printf '%-18s %4s %10s %8s %10s %10s\n' task seed reached_s final_s iterations eval
for run in "$out"/*-s*/; do
  run=${run%/}
  [ -f "$run/metrics.csv" ] || continue
  base=$(basename "$run")
  threshold=$(grep -o '"success_threshold": *[0-9.]*' "$run/plan.json" | head -1 | grep -o '[0-9.]*$')
  awk -F, -v t="${threshold:-0.8}" -v name="${base%-s*}" -v seed="${base##*-s}" \
    -v eval_rate="$(grep -o '"success_rate": *[0-9.]*' "$run/eval.json" 2>/dev/null | grep -o '[0-9.]*$')" '
    NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
    { last = $col["wall_s"]; iterations = $col["iteration"]
      e = $col["eval_success_rate"]
      if ("confirm_success_rate" in col && $col["confirm_success_rate"] != "") e = $col["confirm_success_rate"]
      if (reached == "" && e != "" && e + 0 >= t) reached = $col["wall_s"] }
    END { printf "%-18s %4s %10s %8.1f %10s %9s%%\n", name, seed, (reached == "" ? "-" : sprintf("%.1f", reached)),
          last, iterations, (eval_rate == "" ? "-" : sprintf("%.1f", eval_rate * 100)) }' "$run/metrics.csv"
done

#!/usr/bin/env bash
# One rollout GIF per paper task into docs/videos/, from the ZeroBot runs of the paper sweeps
# (docs/results/<sweep>/sweep/): the first seed whose build is here and that reached the success
# threshold, else the first seed whose build is here.
# Four greedy episodes of the evaluation (seed 0) from the task's camera, 240 px tiles.
#
#   scripts/task_videos.sh            # needs the sweeps' checkpoints (they are not committed)
#
# ZEROBOT_BIN picks the binary (default: the release build).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${ZEROBOT_BIN:-./target/release/zerobot}
mkdir -p docs/videos
built() { # run dir → whether the plan directory it ran from is still here
  [ -d "$(sed -n 's/.*"plan_dir": "\(.*\)".*/\1/p' "$1/run.json")" ]
}
pick() { # sweep task → run dir
  local base="docs/results/$1/sweep/default" run
  for run in "$base/$2-zerobot-s"*; do
    if built "$run" && grep -q '"reached": true' "$run/record.json"; then echo "$run"; return; fi
  done
  for run in "$base/$2-zerobot-s"*; do
    if built "$run"; then echo "$run"; return; fi
  done
  echo "no ZeroBot run of $2 with its build in $base" >&2
  exit 1
}
for task in slide_bowl novel_poses push_up_ramp pull_from_shelf grasp_handle multistage_book; do
  "$bin" render "$(pick real2sim "$task")" --rollout --envs 4 --width 240 -o "docs/videos/$task.gif"
done
"$bin" render "$(pick microwave open_microwave)" --rollout --envs 4 --width 240 -o docs/videos/open_microwave.gif

#!/usr/bin/env bash
# Checks that two zerobot binaries learn the same: trains TASK (default tasks/slide_bowl.yaml)
# over SEEDS with each, under the greedy-window stopping rule (the one both know; OLD_STOPPING and
# NEW_STOPPING give each binary's flag, empty for a binary without --stopping), and compares, run
# for run, the iteration at which training stopped and every column of metrics.csv that is not a
# clock reading (wall_s, rollout_s, update_s). A refactor that keeps the learning must print
# "same" for every seed. Each run stops at the threshold or after MAX_ITERATIONS (default 100;
# the time limit is lifted), so what is compared does not depend on the machine's load: this may
# share the machine (the times would not).
#
#   scripts/same_learning.sh OLD_BIN NEW_BIN [TASK.yaml]
#   SEEDS="0 1 2 3 4" MAX_ITERATIONS=100 OUT=runs/same_learning NEW_STOPPING=greedy-window \
#     scripts/same_learning.sh ...
set -euo pipefail
cd "$(dirname "$0")/.."
old=$1 new=$2 task=${3:-tasks/slide_bowl.yaml}
seeds=${SEEDS:-"0 1 2 3 4"}
out=${OUT:-runs/same_learning}
cap=${MAX_ITERATIONS:-100}
name=$(basename "$task" .yaml)
mkdir -p "$out"
train() { # bin tag seed stopping-flag...
  local bin=$1 tag=$2 seed=$3; shift 3
  local run="$out/$tag-$name-s$seed"
  [ -f "$run/done" ] && return 0
  rm -rf "$run"
  "$bin" train "$task" --seed "$seed" --eval-episodes 0 --max-iterations "$cap" \
    --time-limit 100000 -q -o "$run" "$@" > "$run.log" 2>&1
  touch "$run/done"
}
status=0
for seed in $seeds; do
  train "$old" old "$seed" ${OLD_STOPPING:+--stopping "$OLD_STOPPING"}
  train "$new" new "$seed" --stopping "${NEW_STOPPING:-greedy-window}"
  python3 - "$out/old-$name-s$seed/metrics.csv" "$out/new-$name-s$seed/metrics.csv" "$seed" <<'PY' || status=1
import csv, sys
clocks = {"wall_s", "rollout_s", "update_s"}
a, b = (list(csv.DictReader(open(p))) for p in sys.argv[1:3])
columns = [c for c in a[0] if c in b[0] and c not in clocks] if a and b else []
differ = [(row["iteration"], c) for row, other in zip(a, b) for c in columns if row[c] != other[c]]
same = len(a) == len(b) and not differ
print(f"seed {sys.argv[3]}: old stopped after {len(a)} iterations, new after {len(b)}; "
      f"{len(columns)} columns compared: {'same' if same else 'DIFFERENT ' + str(differ[:3])}")
sys.exit(0 if same else 1)
PY
done
exit $status

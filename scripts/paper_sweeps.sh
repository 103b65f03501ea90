#!/usr/bin/env bash
# The paper's three experiments, one after the other, each resumable (run this again after a kill
# and it goes on where it stopped), then their reports into docs/results/<sweep>/. The sweep
# directories themselves are docs/results/<sweep>/sweep/: their finished runs (records, metrics,
# logs, plans) are committed, so that a fresh checkout resumes the sweep; checkpoints and builds
# are not (docs/results/.gitignore).
#
#   scripts/paper_sweeps.sh [real2sim microwave action_space]
#
# Run it on an otherwise idle machine: the sweeps' times are wall-clock. Needs a release build
# (`cargo build --release`). A sweep that outlives the code it started with should keep its
# binary: copy it aside and give it as ZEROBOT_BIN (every run records the git revision it was
# built from, so run it with GIT_DIR pointing at a worktree of that revision).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${ZEROBOT_BIN:-./target/release/zerobot}
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(real2sim microwave action_space)
for name in "${names[@]}"; do
  "$bin" sweep "sweeps/$name.yaml" -o "docs/results/$name/sweep"
  "$bin" report "docs/results/$name/sweep" -o "docs/results/$name"
done

#!/usr/bin/env bash
# Resume one of the paper's sweeps with the binary it started with, in one command, in a fresh
# checkout as well: a sweep that outlives the code it started with keeps its binary (every run
# records the git revision it was built from; docs/sweeps.md, "One binary per sweep").
#
#   scripts/pinned_sweep.sh REV SWEEP [--executor slurm]
#   scripts/pinned_sweep.sh 39c0ebf real2sim --executor slurm
#   scripts/pinned_sweep.sh REV SWEEP --build-only     (the pinned binary, nothing run)
#
# It checks REV out as a detached worktree beside this one (../sweep-pin-REV), builds it there
# (`cargo build --release --locked`, its own target directory) unless runs/pinned/zerobot-REV is
# already there (seeded from this checkout's target/release when both lock the same dependencies,
# so that only the workspace's own crates build), and runs `zerobot sweep sweeps/SWEEP.yaml -o docs/results/SWEEP/sweep` with that
# binary and GIT_DIR pointing at the worktree, so each run records REV. For the Slurm executor
# (`--executor slurm`, or `kind: slurm` in the sweep file) it first brings up the local single-node Slurm (scripts/slurm_local.sh start). Then the report:
# `runs/pinned/zerobot-REV report docs/results/SWEEP/sweep -o docs/results/SWEEP`.
set -euo pipefail
[ $# -ge 2 ] || { sed -n 2,14p "$0" >&2; exit 2; }
rev=$1
sweep=$2
shift 2
cd "$(dirname "$0")/.."
repo=$(pwd)
full=$(git rev-parse --verify "$rev^{commit}") || { echo "pinned_sweep: no commit $rev" >&2; exit 1; }
short=${full:0:7}
[ -f "sweeps/$sweep.yaml" ] || { echo "pinned_sweep: no sweeps/$sweep.yaml" >&2; exit 1; }
bin=runs/pinned/zerobot-$short
worktree=$repo/../sweep-pin-$short
if [ ! -d "$worktree" ]; then
  git worktree add --detach "$worktree" "$full" >/dev/null
fi
if [ ! -x "$bin" ]; then
  echo "pinned_sweep: building $short in $worktree (a release build: minutes)"
  # A fresh worktree's build starts from this checkout's release build where both lock the same
  # dependencies: the dependencies are then fresh and only the workspace's crates build. cargo's
  # fingerprints of path crates are relative to the workspace, so the worktree's sources, checked
  # out before the copied artifacts were built, would read as fresh and the binary would be this
  # checkout's code: every tracked file of the worktree is touched first, and a build that did not
  # compile the worktree's own zerobot crate is refused.
  seeded=""
  if [ ! -d "$worktree/target/release" ] && [ -d target/release ] \
    && cmp -s Cargo.lock "$worktree/Cargo.lock"; then
    mkdir -p "$worktree/target"
    cp -a target/release "$worktree/target/"
    (cd "$worktree" && git ls-files -z | xargs -0 touch)
    seeded=1
  fi
  log=$(mktemp)
  (cd "$worktree" && cargo build --release --locked 2>&1 | tee "$log")
  if [ -n "$seeded" ] && ! grep -Eq "Compiling zerobot v[0-9.]+ \(.*/sweep-pin-$short\)" "$log"; then
    echo "pinned_sweep: the build seeded from target/release did not compile $worktree's own" \
      "zerobot crate; remove $worktree/target and run again" >&2
    rm -f "$log"
    exit 1
  fi
  rm -f "$log"
  mkdir -p runs/pinned
  cp "$worktree/target/release/zerobot" "$bin.tmp" && mv "$bin.tmp" "$bin"
fi
if [ "${1:-}" = "--build-only" ]; then
  echo "pinned_sweep: $bin"
  exit 0
fi
# The local Slurm, where this run or the sweep file asks for the Slurm executor.
if [[ " $* " == *" --executor slurm "* || " $* " == *" --executor=slurm "* ]] \
  || grep -Eq '^\s*kind:\s*slurm' "sweeps/$sweep.yaml"; then
  bash scripts/slurm_local.sh start
fi
export GIT_DIR
GIT_DIR=$(git rev-parse --path-format=absolute --git-common-dir)/worktrees/$(basename "$worktree")
[ -d "$GIT_DIR" ] || { echo "pinned_sweep: $GIT_DIR is not a worktree's git directory" >&2; exit 1; }
exec "$bin" sweep "sweeps/$sweep.yaml" -o "docs/results/$sweep/sweep" "$@"

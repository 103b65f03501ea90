#!/usr/bin/env bash
# zerobot and MuJoCo side by side on a task's scene: `zerobot bench mujoco` times the scripted
# push in zerobot and writes the scene as MJCF with the palm's motion, then
# scripts/mujoco_side_by_side.py replays that motion in MuJoCo (from its PyPI wheel, installed into
# .venv-mujoco on first use) and prints both rates, their ratio and how far apart the engines
# leave the object.
#
#   scripts/mujoco_bench.sh [TASK.yaml] [--envs N] [--steps N] [--threads N]   (default tasks/slide_bowl.yaml)
#
# Run it on an otherwise idle machine, release build (`cargo build --release`): the rates are
# wall-clock.
set -euo pipefail
cd "$(dirname "$0")/.."
task=${1:-tasks/slide_bowl.yaml}
[ $# -gt 0 ] && shift
bin=${BIN:-./target/release/zerobot}
venv=.venv-mujoco
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import mujoco" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet "mujoco==4.0.0" numpy
fi
out=runs/mujoco/$(basename "$task" .yaml)
"$bin" bench mujoco "$task" -o "$out" "$@"
threads=2
prev=""
for a in "$@"; do [ "$prev" = "--threads" ] && threads=$a; prev=$a; done
"$venv/bin/python" scripts/mujoco_side_by_side.py "$out" --threads "$threads"

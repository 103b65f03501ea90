# yaml-language-server: $schema=../schema/sweep.schema.json
# Issue 12's decision on `grasp_base_waits` (docs/learning.md, "A grasp's base may wait for its
# fingers"): the three tasks whose policies grasp, five seeds each, zerobot with the grasp's
# goal-flow base from its first step (the default group) and with the base waiting while the
# fingers close (`waits`). Judged on the time to the confirmed threshold and the final
# 2,560-episode evaluation in the training world.
#
#   scripts/pinned_sweep.sh REV grasp_wait   # or: zerobot sweep sweeps/grasp_wait.yaml -o docs/results/grasp_wait/sweep
#   zerobot report docs/results/grasp_wait/sweep -o docs/results/grasp_wait
version: 1
sweep: grasp_wait
description: A grasp's goal-flow base from its first step vs waiting while the fingers close.
tasks:
  - ../tasks/multistage_book.yaml
  - ../tasks/grasp_handle.yaml
  - ../tasks/novel_poses.yaml
variants: [zerobot]
seeds: 5
time_limit_s: 400
evaluation:
  envs: 256
  episodes: 10
  on: [trained]
executor:
  jobs: 1
  threads_per_job: 2
groups:
  - name: waits
    description: The grasp's goal-flow base waits while the fingers close.
    training:
      grasp_base_waits: true

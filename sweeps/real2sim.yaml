# yaml-language-server: $schema=../schema/sweep.schema.json
# The paper's real2sim comparison (ZeroBot, RA-L 2026, Fig. 4 and 5; conclusions 1-3): the six
# rigid-object tasks, each trained on the generated mesh (zerobot), on the partial view's Poisson
# mesh (zb_noprior) and on the nearest mesh retrieved from the third-party library (acdc_nn), then
# evaluated in the world it trained in and on the real-object stand-in (the task's reference mesh,
# perceived through the trained mesh at its tracked pose: `zerobot eval --transfer`).
#
#   zerobot sweep sweeps/real2sim.yaml -o docs/results/real2sim/sweep   # resumable: run it again to go on
#   zerobot report docs/results/real2sim/sweep -o docs/results/real2sim
version: 1
sweep: real2sim
description: Generated vs partial vs retrieved meshes, judged on the real-object stand-in.
tasks:
  - ../tasks/multistage_book.yaml
  - ../tasks/push_up_ramp.yaml
  - ../tasks/slide_bowl.yaml
  - ../tasks/novel_poses.yaml
  - ../tasks/pull_from_shelf.yaml
  - ../tasks/grasp_handle.yaml
variants: [zerobot, zb_noprior, acdc_nn]
seeds: 3
time_limit_s: 400
evaluation:
  # 1,280 episodes per evaluation (the paper: 256 x 10); success judged when the episode ends.
  envs: 256
  episodes: 5
  on: [trained, transfer]
executor:
  jobs: 1
  threads_per_job: 2

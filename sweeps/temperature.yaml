# yaml-language-server: $schema=../schema/sweep.schema.json
# Issue 12's study of the contact selection's temperature T in p = (1−K)·softmax(V/T) + K/N
# (`training.contact_sampler.temperature`, 0.1 by default) on the three tasks that miss the 120 s
# median. On pull_from_shelf every seed's greedy success collapsed within ten iterations of the
# value warm-up's end (K 0.9 → 0.1: seed 1 from 23 % to 0 %, seed 4 from 24 % to 2 %, and 0–9 %
# for 20–40 iterations; docs/benchmarks.md, "The contact selection's temperature"); with
# T = 1.0 neither seed collapsed (50 iterations), and K = 0.3 at T = 0.1 collapsed as before.
# Run with two seeds (below). The default group is grasp_handle's seed 0 only: the five-seed defaults of the same training
# code are the warm-up sweep's default group (pull_from_shelf, push_up_ramp; docs/results/warmup)
# and grasp_ppo's (grasp_handle). Judged on the time to the confirmed threshold and the final
# 2,560-episode evaluation in the training world.
#
#   zerobot sweep sweeps/temperature.yaml -o docs/results/temperature/sweep [--executor slurm]
#   zerobot report docs/results/temperature/sweep -o docs/results/temperature
version: 1
sweep: temperature
description: The contact selection's softmax temperature on pull_from_shelf, grasp_handle and push_up_ramp.
tasks:
  - ../tasks/grasp_handle.yaml
variants: [zerobot]
seeds: [0]
time_limit_s: 400
evaluation:
  envs: 256
  episodes: 10
  on: [trained]
executor:
  jobs: 1
  threads_per_job: 2
groups:
  - name: t1
    description: T = 1.0 (softmax over V/1.0 instead of V/0.1).
    tasks:
      - ../tasks/pull_from_shelf.yaml
      - ../tasks/grasp_handle.yaml
      - ../tasks/push_up_ramp.yaml
    # Two seeds, not five: the first four cells all lost to the default (grasp_handle s0 61.7 %
    # final where the default confirmed, s1 0 % from iteration 60 on; pull_from_shelf s0 235
    # iterations against 160; push_up_ramp s0 20.8 % against 51.2 %), so seeds 2–4 were
    # cancelled for the node's next sweeps (docs/benchmarks.md).
    seeds: [0, 1]
    training:
      contact_sampler:
        temperature: 1.0

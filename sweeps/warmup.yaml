# yaml-language-server: $schema=../schema/sweep.schema.json
# Issue 12's study of the value warm-up's length (docs/benchmarks.md, "A 20-episode value
# warm-up by default"): the two tasks that miss the 120 s median, five seeds each, with the
# task's own warm-up (the default group: 20 episodes per env, zerobot's default), with 50, and
# on push_up_ramp with 100 (`training.contact_sampler.warmup_episodes`). One seed with 50
# confirmed pull_from_shelf after 85 iterations against 160 with 20, and lifted push_up_ramp's
# final success from 42.7 to 59.8 %. Judged on the time to the confirmed threshold and the
# final 2,560-episode evaluation in the training world.
#
#   zerobot sweep sweeps/warmup.yaml -o docs/results/warmup/sweep [--executor slurm]
#   zerobot report docs/results/warmup/sweep -o docs/results/warmup
version: 1
sweep: warmup
description: The value warm-up's length (episodes per env) on pull_from_shelf and push_up_ramp.
tasks:
  - ../tasks/pull_from_shelf.yaml
  - ../tasks/push_up_ramp.yaml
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
  - name: warmup_50
    description: 50 warm-up episodes per env.
    training:
      contact_sampler:
        warmup_episodes: 50
  - name: warmup_100
    description: 100 warm-up episodes per env, on push_up_ramp only (the one 50 helped most).
    tasks: [../tasks/push_up_ramp.yaml]
    training:
      contact_sampler:
        warmup_episodes: 100

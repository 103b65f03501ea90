# yaml-language-server: $schema=../schema/sweep.schema.json
# Issue 12's study of PPO's step size on grasp_handle (docs/benchmarks.md, "Training's success
# against the evaluations'"): its policies collapse and recover (seed 2: the greedy window at 4 %
# over iterations 140–200, then 76 %; seed 0 trained with the settle: 61 % → 1 %), with updates at
# an approximate KL of 0.02–0.03 and clip fractions of 0.25–0.33. Five seeds each at the task's
# learning rate (the default group: 1e-3), at 5e-4 and 3e-4 (`training.ppo.learning_rate`), and
# with the update stopped at an approximate KL of 0.015 (`training.ppo.target_kl`), and with an
# entropy bonus of 0.01 (`training.ppo.entropy_coef`; the default 0 lets the entropy fall all run).
# Judged on the time to the confirmed threshold and the final 2,560-episode evaluation in the
# training world.
#
#   scripts/pinned_sweep.sh REV grasp_ppo --executor slurm   # or: zerobot sweep sweeps/grasp_ppo.yaml -o docs/results/grasp_ppo/sweep
#   zerobot report docs/results/grasp_ppo/sweep -o docs/results/grasp_ppo
version: 1
sweep: grasp_ppo
description: PPO's step size and entropy on grasp_handle (learning rate 1e-3, 5e-4, 3e-4; a KL-limited update; an entropy bonus).
tasks: [../tasks/grasp_handle.yaml]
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
  - name: lr_5e4
    description: Half the learning rate.
    training:
      ppo:
        learning_rate: 0.0005
  - name: lr_3e4
    description: Three tenths of the learning rate.
    training:
      ppo:
        learning_rate: 0.0003
  - name: target_kl
    description: The task's learning rate, each update stopped after the epoch whose KL passes 0.015.
    training:
      ppo:
        target_kl: 0.015
  - name: entropy_001
    description: The task's learning rate with an entropy bonus of 0.01 (the entropy falls all run without one).
    training:
      ppo:
        entropy_coef: 0.01

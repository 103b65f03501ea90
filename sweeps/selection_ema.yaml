# yaml-language-server: $schema=../schema/sweep.schema.json
# Issue 12's study of the selection critic (`training.contact_sampler.selection_ema`): contacts
# scored by an exponential moving average of V's parameters (θ̄ ← d·θ̄ + (1 − d)·θ after every
# update) instead of by V itself. Why: pull_from_shelf's greedy success collapses within three
# updates of the value warm-up's end (seed 1: 33.6 % greedy at iteration 20, 0 % at 23 and 26),
# and swapping the networks of those checkpoints shows it is V's updates that break the contact
# choice, not the policy's: the policy of iteration 26 with the critic of iteration 20 scores
# 22.3 %, the policy of 20 with the critic of 26 0 % (docs/benchmarks.md, "The selection
# critic"). Probes (50 iterations): d = 0.9 kept seeds 1 and 4 at 23–46 % and 46–85 % where the
# default fell to 0 %, seed 4 confirmed 80 % at iteration 45 (the default took 105); d = 0.97
# was slow to leave its random start (seed 1 2–5 % until iteration 30, 57 % at 50).
# The default group is pull_from_shelf's seed 1, run by the same binary; the five-seed defaults
# are runs of the same training code (d = 0 repeats them bit for bit): pull_from_shelf's in
# docs/benchmarks.md ("A 20-episode value warm-up by default"), grasp_handle's in grasp_ppo's
# default group. Judged on the iterations to the confirmed threshold and the final 2,560-episode
# evaluation.
#
#   scripts/pinned_sweep.sh REV selection_ema --executor slurm
#   zerobot report docs/results/selection_ema/sweep -o docs/results/selection_ema
version: 1
sweep: selection_ema
description: Contacts scored by a moving average of V (d = 0.9) against V itself, on the three slow tasks.
tasks:
  - ../tasks/pull_from_shelf.yaml
variants: [zerobot]
seeds: [1]
time_limit_s: 400
evaluation:
  envs: 256
  episodes: 10
  on: [trained]
executor:
  jobs: 1
  threads_per_job: 2
groups:
  - name: ema90
    description: The selection critic at d = 0.9, on the tasks that miss the 120 s median.
    tasks:
      - ../tasks/pull_from_shelf.yaml
      - ../tasks/grasp_handle.yaml
      - ../tasks/push_up_ramp.yaml
    seeds: [0, 1, 2, 3, 4]
    training:
      contact_sampler:
        selection_ema: 0.9
  # A second group, `ema90_others` (d = 0.9 on slide_bowl, novel_poses, open_microwave and
  # multistage_book, the tasks within the criterion), was cancelled before it started: the
  # first nine cells of `ema90` lost on four (pull_from_shelf s1 and s2, grasp_handle s0 and s1)
  # and won on three, so d = 0.9 is not a default to check for regressions
  # (docs/benchmarks.md, "The selection critic").

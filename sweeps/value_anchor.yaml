# yaml-language-server: $schema=../schema/sweep.schema.json
# Issue 12's study of the value anchor (`training.contact_sampler.value_anchor`): V's loss also
# holds V's values of up to 16 candidates per sampled contact decision that the decision did not
# take at their values before the update (weight β·value_coef). Why: pull_from_shelf's greedy
# success collapses within three updates of the value warm-up's end because V's updates on the
# concentrated draws reorder the candidates it stopped visiting (docs/benchmarks.md, "The
# selection critic"); a slower critic for the selection (selection_ema) removed the collapse but
# lagged where V was right and lost 5 of 10 cells. Probes (50 iterations, pull_from_shelf): at
# β = 1 seed 1's greedy window went 9 12 35 52 38 14 24 45 52 55 % (the default's 3 14 20 23 16
# and then 0 % from iteration 30 on), seed 4's 28 27 27 30 30 54 77 38 43 87 % and confirmed at
# iteration 50 (the default at 105); β = 10 held seed 1 at 5–29 % until iteration 25, then 43–74 %,
# and seed 4 at 10–60 %.
# The default group is push_up_ramp seeds 2–4, seeds whose default was not yet measured at this
# training code (seeds 3 and 4 added after the anchor's five push_up_ramp cells, to judge them); the other defaults are runs of the same training code (β = 0 trains bit for bit
# as before the key existed): pull_from_shelf's in docs/benchmarks.md ("A 20-episode value
# warm-up by default"), grasp_handle's in grasp_ppo's default group, push_up_ramp s0 and s1 in the
# warm-up sweep's and the temperature sweep's. Judged on the iterations to the confirmed
# threshold and the final 2,560-episode evaluation.
#
#   scripts/pinned_sweep.sh REV value_anchor --executor slurm
#   zerobot report docs/results/value_anchor/sweep -o docs/results/value_anchor
version: 1
sweep: value_anchor
description: V's values of untaken candidates held in its loss (β = 1) against the paper's loss, on the three slow tasks.
tasks:
  - ../tasks/push_up_ramp.yaml
variants: [zerobot]
seeds: [2, 3, 4]
time_limit_s: 400
evaluation:
  envs: 256
  episodes: 10
  on: [trained]
executor:
  jobs: 1
  threads_per_job: 2
groups:
  - name: anchor1
    description: The value anchor at β = 1, on the tasks that miss the 120 s median.
    tasks:
      - ../tasks/pull_from_shelf.yaml
      - ../tasks/grasp_handle.yaml
      - ../tasks/push_up_ramp.yaml
    seeds: [0, 1, 2, 3, 4]
    training:
      contact_sampler:
        value_anchor: 1
  # Added after the first three groups finished (pull_from_shelf adopted β = 1 in its task file):
  # the four tasks that meet the issue's 120 s median at the default, to see whether β = 1 could
  # be the default. Their defaults are the runs of "A 20-episode value warm-up by default"
  # (docs/benchmarks.md), the same training code.
  - name: anchor1_passing
    description: The value anchor at β = 1 on the four tasks that meet the 120 s median at the default.
    tasks:
      - ../tasks/slide_bowl.yaml
      - ../tasks/open_microwave.yaml
      - ../tasks/multistage_book.yaml
      - ../tasks/novel_poses.yaml
    seeds: [0, 1, 2, 3, 4]
    training:
      contact_sampler:
        value_anchor: 1

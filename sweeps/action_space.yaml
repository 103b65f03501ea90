# yaml-language-server: $schema=../schema/sweep.schema.json
# The paper's action-space ablation (Fig. 6; conclusion 4) on SlideBowl: ZeroBot's contact action
# space with residual (zerobot) or direct (zerobot_dir) actions, the contact location by an octree
# zoom (crl_octree), an open-loop trajectory optimiser with a contact reward (trajopt_rew), and
# Cartesian end-effector policies from the home pose with and without a contact reward
# (nocontact_rew, nocontact).
#
# The default group is zerobot's own setting. Where it differs from the paper's, a group shows the
# paper's, one difference at a time and all together:
# - one_contact: a single contact action per episode (the paper's single-stage setting); zerobot
#   re-contacts every 10 policy steps.
# - envs_256: 256 parallel envs (the paper's); zerobot trains 64.
# - checkpoint_stopping: every checkpoint evaluated on 256 envs x 10 episodes (the paper's rule);
#   zerobot stops on a greedy window of 128 episodes.
# - paper_protocol: all three at once, for zerobot and zerobot_dir.
# - end_at_success: training episodes end at the first step in the goal (zerobot's default until
#   2026-12-16; now they run to the horizon with success judged at the last step, where every
#   evaluation judges it, and policies ended at success learn to get there, not to stay).
# Fair chances for the baselines where the paper is silent:
# - cartesian_horizon: 60 control steps (the default 20 steps of at most 2 cm cannot reach the
#   bowl's far side from the home pose 30 cm above it and push it 15 cm).
# - paper_30min: the paper's 30 minutes for NoContAct and NoContAct-Rew ("barely learns after 30
#   minutes"), two seeds, 60 steps.
# - octree_table_top: CRL-Octree's root. By default it is the task's workspace (2 x 2 x 1.8 m,
#   final cells 6 cm); this group gives it the table top, 0.8 x 0.8 x 0.4 m (cells 2.5 cm).
#
#   zerobot sweep sweeps/action_space.yaml -o docs/results/action_space/sweep   # resumable: run it again to go on
#   zerobot report docs/results/action_space/sweep -o docs/results/action_space
version: 1
sweep: action_space
description: Which action space learns SlideBowl fastest.
tasks: [../tasks/slide_bowl.yaml]
variants: [zerobot, zerobot_dir, crl_octree, trajopt_rew, nocontact_rew, nocontact]
seeds: 3
time_limit_s: 400
evaluation:
  envs: 256
  episodes: 5
  on: [trained]
executor:
  jobs: 1
  threads_per_job: 2
groups:
  - name: one_contact
    variants: [zerobot]
    training: {contact_every: episode}
  - name: envs_256
    variants: [zerobot]
    training: {envs: 256}
  - name: checkpoint_stopping
    variants: [zerobot]
    training:
      stopping: {rule: checkpoint_eval, envs: 256, episodes: 10}
  - name: paper_protocol
    variants: [zerobot, zerobot_dir]
    training:
      contact_every: episode
      envs: 256
      stopping: {rule: checkpoint_eval, envs: 256, episodes: 10}
  - name: end_at_success
    variants: [zerobot, zerobot_dir]
    training: {episode_end: success}
  - name: cartesian_horizon
    variants: [nocontact, nocontact_rew, trajopt_rew]
    training: {episode_steps: 60}
  - name: paper_30min
    variants: [nocontact, nocontact_rew]
    seeds: 2
    time_limit_s: 1800
    training: {episode_steps: 60}
  - name: octree_table_top
    variants: [crl_octree]
    training:
      workspace: {min: [0.1, -0.4, 0.0], max: [0.9, 0.4, 0.4]}

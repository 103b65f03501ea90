# yaml-language-server: $schema=../schema/task.schema.json
# PullFromShelf (ZeroBot, RA-L 2026): pull the bottle out of a cluttered shelf, where most grasps
# collide with the shelf or the clutter. One clear view of the bottle is all the method needs.
version: 1
name: pull_from_shelf
description: Pull the bottle 10 cm out of the cluttered shelf.

object:
  name: bottle
  view:
    rgb: assets/pull_from_shelf/view/rgb.png
    depth: assets/pull_from_shelf/view/depth.png
    depth_scale: 0.001
    mask: assets/pull_from_shelf/view/mask.png
    camera:
      intrinsics: {fx: 280, fy: 280, cx: 159.5, cy: 119.5, width: 320, height: 240}
      look_at: {eye: [0.1, 0, 0.3], target: [0.52, 0, 0.2]}
  mesh:
    # Stand-in for an image-to-3D output (see tasks/assets/README.md).
    generated: assets/objects/bottle/generated.obj
    reference: assets/objects/bottle/reference.obj

scene:
  background:
    - name: table
      box: {size: [1.2, 1.0, 0.04]}
      pose: {position: [0.5, 0.0, -0.02]}
    - name: shelf
      # The shelf unit with its clutter, already in world coordinates.
      mesh: {path: assets/backgrounds/shelf.obj}

goal:
  relative_pose: {position: [-0.10, 0.0, 0.0]}
  success:
    position_tolerance: 0.03

stages:
  - name: pull
    contacts: [grasp, push]
    policy_steps: 10

training:
  envs: 64
  episode_steps: 20
  time_limit_s: 400
  success_threshold: 0.8
  contact_sampler:
    # The value anchor at β = 1, not the paper's loss (0): V's loss also holds its values of the
    # candidates a sampled decision did not take (docs/learning.md, "The value anchor"). Without
    # it the greedy success collapses when the value warm-up ends; with it seeds 0–4 confirmed
    # 80 % after 35–125 iterations (median 60, 108.2 s) against 40–160 (median 120)
    # (docs/benchmarks.md, "The value anchor", sweeps/value_anchor.yaml).
    value_anchor: 1

baselines: [zb_noprior, acdc_nn, oracle_mesh]

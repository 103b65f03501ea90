# yaml-language-server: $schema=../schema/task.schema.json
# PushUpRamp (ZeroBot, RA-L 2026): push or roll the can up the ramp to the platform at its top.
# Rolling needs the unseen side of the can to be round: the generated mesh must complete it.
version: 1
name: push_up_ramp
description: Push or roll the can up the ramp onto the platform.

object:
  name: can
  view:
    rgb: assets/push_up_ramp/view/rgb.png
    depth: assets/push_up_ramp/view/depth.png
    depth_scale: 0.001
    mask: assets/push_up_ramp/view/mask.png
    camera:
      intrinsics: {fx: 280, fy: 280, cx: 159.5, cy: 119.5, width: 320, height: 240}
      look_at: {eye: [0.1, -0.3, 0.35], target: [0.55, 0, 0.03]}
  mesh:
    # Stand-in for an image-to-3D output (see tasks/assets/README.md).
    generated: assets/objects/can/generated.obj
    reference: assets/objects/can/reference.obj

scene:
  background:
    - name: table
      box: {size: [1.2, 1.0, 0.04]}
      pose: {position: [0.5, 0.0, -0.02]}
    - name: ramp
      ramp: {length: 0.30, width: 0.30, height: 0.06}
      pose: {position: [0.60, 0.0, 0.03]}
    - name: platform
      box: {size: [0.20, 0.30, 0.06]}
      pose: {position: [0.85, 0.0, 0.03]}

goal:
  # The can may roll: only where it ends up counts.
  relative_pose: {position: [0.45, 0.0, 0.06]}
  success:
    position_tolerance: 0.05

stages:
  - name: push
    contacts: [push]
    policy_steps: 10

training:
  envs: 64
  episode_steps: 30
  time_limit_s: 400
  success_threshold: 0.8

baselines: [zb_noprior, acdc_nn, oracle_mesh]

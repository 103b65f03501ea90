# yaml-language-server: $schema=../schema/task.schema.json
# MultiStageBook (ZeroBot, RA-L 2026): nudge the book towards the edge of the box to expose valid
# grasps (but not so far that it falls off), then grasp it and lift it. Two contact actions: only
# pushes may be sampled first, only grasps second. Just grasping counts as failure.
version: 1
name: multistage_book
description: Nudge the book over the edge of the box, then grasp it and raise it.

object:
  name: book
  view:
    rgb: assets/multistage_book/view/rgb.png
    depth: assets/multistage_book/view/depth.png
    depth_scale: 0.001
    mask: assets/multistage_book/view/mask.png
    camera:
      intrinsics: {fx: 280, fy: 280, cx: 159.5, cy: 119.5, width: 320, height: 240}
      look_at: {eye: [0.15, -0.2, 0.45], target: [0.5, 0, 0.13]}
  mesh:
    # Stand-in for an image-to-3D output (see tasks/assets/README.md).
    generated: assets/objects/book/generated.obj
    reference: assets/objects/book/reference.obj

scene:
  background:
    - name: table
      box: {size: [1.2, 1.0, 0.04]}
      pose: {position: [0.5, 0.0, -0.02]}
    - name: platform
      box: {size: [0.30, 0.30, 0.12]}
      pose: {position: [0.5, 0.0, 0.06]}

goal:
  relative_pose: {position: [0.0, 0.10, 0.10]}
  success:
    com_raised_at_least: 0.05

stages:
  - name: nudge
    contacts: [push]
    policy_steps: 10
  - name: grasp
    contacts: [grasp]
    policy_steps: 15

training:
  envs: 64
  time_limit_s: 400
  success_threshold: 0.8

baselines: [zb_noprior, acdc_nn, oracle_mesh]

# yaml-language-server: $schema=../schema/task.schema.json
# NovelPoses (ZeroBot, RA-L 2026): grasp and lift the tea bottle. In training it starts anywhere in
# a 20 × 20 cm square with any yaw; at test it starts from new poses in that square.
version: 1
name: novel_poses
description: Grasp and lift the tea bottle from random poses in a 20 x 20 cm area.

object:
  name: tea_bottle
  view:
    rgb: assets/novel_poses/view/rgb.png
    depth: assets/novel_poses/view/depth.png
    depth_scale: 0.001
    mask: assets/novel_poses/view/mask.png
    camera:
      intrinsics: {fx: 280, fy: 280, cx: 159.5, cy: 119.5, width: 320, height: 240}
      look_at: {eye: [0.2, -0.15, 0.4], target: [0.5, 0, 0.08]}
  mesh:
    # Stand-in for an image-to-3D output (see tasks/assets/README.md).
    generated: assets/objects/tea_bottle/generated.obj
    reference: assets/objects/tea_bottle/reference.obj

scene:
  background:
    - name: table
      box: {size: [1.2, 1.0, 0.04]}
      pose: {position: [0.5, 0.0, -0.02]}

goal:
  relative_pose: {position: [0.0, 0.0, 0.10]}
  success:
    position_tolerance: 0.03

stages:
  - name: grasp
    contacts: [grasp]
    policy_steps: 10

randomize:
  position_xy: [0.20, 0.20]
  yaw_deg: [-180, 180]

training:
  envs: 64
  episode_steps: 20
  time_limit_s: 400
  success_threshold: 0.8

baselines: [zb_noprior, acdc_nn, oracle_mesh]

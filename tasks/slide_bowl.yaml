# yaml-language-server: $schema=../schema/task.schema.json
# SlideBowl (ZeroBot, RA-L 2026): slide the bowl along the table towards the robot by pushing
# from its far side, which the camera never saw: the generated mesh must get it right.
version: 1
name: slide_bowl
description: Slide the bowl 15 cm towards the robot by pushing its unseen far side.

object:
  name: bowl
  view:
    rgb: assets/slide_bowl/view/rgb.png
    depth: assets/slide_bowl/view/depth.png
    depth_scale: 0.001
    mask: assets/slide_bowl/view/mask.png
    camera:
      intrinsics: {fx: 280, fy: 280, cx: 159.5, cy: 119.5, width: 320, height: 240}
      look_at: {eye: [0.20, 0.0, 0.38], target: [0.55, 0.0, 0.03]}
  mesh:
    # Stand-in for an image-to-3D output (see tasks/assets/README.md).
    generated: assets/objects/bowl/generated.obj
    reference: assets/objects/bowl/reference.obj

scene:
  background:
    - name: table
      box: {size: [1.2, 1.0, 0.04]}
      pose: {position: [0.5, 0.0, -0.02]}

goal:
  relative_pose: {position: [-0.15, 0.0, 0.0]}
  success:
    position_tolerance: 0.03

stages:
  - name: push
    contacts: [push]
    policy_steps: 10

training:
  envs: 64
  episode_steps: 20
  time_limit_s: 400
  success_threshold: 0.8

baselines: [zb_noprior, acdc_nn, oracle_mesh, nocontact, nocontact_rew, trajopt_rew, crl_octree, zerobot_dir]

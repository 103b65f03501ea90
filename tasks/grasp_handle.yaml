# yaml-language-server: $schema=../schema/task.schema.json
# GraspHandle (ZeroBot, RA-L 2026): grasp the tumbler by its handle and lift it. The handle is only
# partly visible in the view (self-occlusion), yet it is what the grasp needs.
version: 1
name: grasp_handle
description: Grasp the tumbler and lift it 10 cm.

object:
  name: tumbler
  view:
    rgb: assets/grasp_handle/view/rgb.png
    depth: assets/grasp_handle/view/depth.png
    depth_scale: 0.001
    mask: assets/grasp_handle/view/mask.png
    camera:
      intrinsics: {fx: 280, fy: 280, cx: 159.5, cy: 119.5, width: 320, height: 240}
      look_at: {eye: [0.15, -0.1, 0.4], target: [0.5, 0, 0.06]}
  mesh:
    # Stand-in for an image-to-3D output (see tasks/assets/README.md).
    generated: assets/objects/tumbler/generated.obj
    reference: assets/objects/tumbler/reference.obj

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

training:
  envs: 64
  episode_steps: 20
  time_limit_s: 400
  success_threshold: 0.8
  contact_sampler:
    # The value warm-up of 2 episodes per env, not the default 20: with 20, seeds 1 and 2 did not
    # confirm 80 % within 400 s (52 % and 51 % final) where 2 confirmed seed 1 after 205
    # iterations and reached 72 % on seed 2 (docs/benchmarks.md, "A 20-episode value warm-up by
    # default").
    warmup_episodes: 2

baselines: [zb_noprior, acdc_nn, oracle_mesh]

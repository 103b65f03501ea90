# yaml-language-server: $schema=../schema/task.schema.json
# OpenMicrowave (ZeroBot, RA-L 2026, articulated extension): grasp the door's handle and open the
# door. As in the paper the articulation (URDF, hinge, limits) is given; the door's pose is tracked.
version: 1
name: open_microwave
description: Open the microwave door to at least 60 degrees.

object:
  name: microwave
  view:
    rgb: assets/open_microwave/view/rgb.png
    depth: assets/open_microwave/view/depth.png
    depth_scale: 0.001
    mask: assets/open_microwave/view/mask.png
    camera:
      intrinsics: {fx: 280, fy: 280, cx: 159.5, cy: 119.5, width: 320, height: 240}
      look_at: {eye: [-0.05, -0.4, 0.55], target: [0.65, 0, 0.14]}
  mesh:
    # Stand-in for an image-to-3D output (see tasks/assets/README.md).
    generated: assets/objects/microwave/generated.obj
    reference: assets/objects/microwave/reference.obj

scene:
  background:
    - name: table
      box: {size: [1.2, 1.0, 0.04]}
      pose: {position: [0.5, 0.0, -0.02]}

articulation:
  urdf: assets/objects/microwave/microwave.urdf
  joint: door_hinge
  tracked_link: door
  world_from_base: {position: [0.65, 0.0, 0.14]}
  # The door's part of the fitted mesh (given, as in the paper): what lies in front of the body's
  # front face (x = -0.225 in the body frame) over the door's span, clear of the table by 5 mm;
  # the rest is the body.
  segmentation:
    - link: door
      box: {center: [-0.27, -0.04, 0.0], size: [0.084, 0.25, 0.27]}

goal:
  # The body stays where it is; the door opens.
  relative_pose: {position: [0.0, 0.0, 0.0]}
  success:
    joint_at_least_deg: 60

stages:
  - name: open
    contacts: [grasp, push]
    policy_steps: 10

training:
  envs: 64
  episode_steps: 30
  time_limit_s: 400
  success_threshold: 0.8

baselines: [oracle_mesh, zb_noprior]

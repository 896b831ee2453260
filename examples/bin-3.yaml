# bin-2's cell with a third gripper that reaches only the north bin (see benchmarks/bench_budget.py)
name: bin-3
description: bin-2 with a third gripper north of the bins that reaches only the north one; eight cubes, two of them moved
  within the north bin.
robots:
- name: left
  urdf: builtin:gripper
  base:
    xyz: [-0.5, -0.1, 0.0]
    yaw_deg: 0.0
  rest: [2.5, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
- name: right
  urdf: builtin:gripper
  base:
    xyz: [0.5, 0.1, 0.0]
    yaw_deg: 180.0
  rest: [2.5, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
- name: north
  urdf: builtin:gripper
  base:
    xyz: [0.0, 0.85, 0.0]
    yaw_deg: -90.0
  rest: [2.5, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
obstacles:
- name: table
  size: [1.4, 1.4, 0.05]
  xyz: [0.0, 0.0, -0.025]
- name: bin-n-wall-s
  size: [0.5, 0.01, 0.1]
  xyz: [0.0, 0.054999999999999986, 0.05]
- name: bin-n-wall-n
  size: [0.5, 0.01, 0.1]
  xyz: [0.0, 0.545, 0.05]
- name: bin-n-wall-w
  size: [0.01, 0.48, 0.1]
  xyz: [-0.245, 0.3, 0.05]
- name: bin-n-wall-e
  size: [0.01, 0.48, 0.1]
  xyz: [0.245, 0.3, 0.05]
- name: bin-s-wall-s
  size: [0.5, 0.01, 0.1]
  xyz: [0.0, -0.545, 0.05]
- name: bin-s-wall-n
  size: [0.5, 0.01, 0.1]
  xyz: [0.0, -0.054999999999999986, 0.05]
- name: bin-s-wall-w
  size: [0.01, 0.48, 0.1]
  xyz: [-0.245, -0.3, 0.05]
- name: bin-s-wall-e
  size: [0.01, 0.48, 0.1]
  xyz: [0.245, -0.3, 0.05]
objects:
- name: cube-0
  size: [0.06, 0.06, 0.06]
  xyz: [-0.12, 0.15, 0.03]
- name: cube-1
  size: [0.06, 0.06, 0.06]
  xyz: [0.12, 0.27, 0.03]
- name: cube-2
  size: [0.06, 0.06, 0.06]
  xyz: [0.0, 0.39, 0.03]
- name: cube-3
  size: [0.06, 0.06, 0.06]
  xyz: [0.12, -0.15, 0.03]
- name: cube-4
  size: [0.06, 0.06, 0.06]
  xyz: [-0.12, -0.27, 0.03]
- name: cube-5
  size: [0.06, 0.06, 0.06]
  xyz: [0.0, -0.39, 0.03]
- name: cube-6
  size: [0.06, 0.06, 0.06]
  xyz: [-0.12, 0.27, 0.03]
- name: cube-7
  size: [0.06, 0.06, 0.06]
  xyz: [0.12, 0.39, 0.03]
tasks:
- type: pick_place
  name: move-cube-0
  object: cube-0
  goal:
    xyz: [0.0, -0.15, 0.03]
- type: pick_place
  name: move-cube-1
  object: cube-1
  goal:
    xyz: [0.12, -0.39, 0.03]
- type: pick_place
  name: move-cube-2
  object: cube-2
  goal:
    xyz: [-0.12, -0.15, 0.03]
- type: pick_place
  name: move-cube-3
  object: cube-3
  goal:
    xyz: [-0.12, 0.39, 0.03]
- type: pick_place
  name: move-cube-4
  object: cube-4
  goal:
    xyz: [0.0, 0.15, 0.03]
- type: pick_place
  name: move-cube-5
  object: cube-5
  goal:
    xyz: [0.12, -0.27, 0.03]
- type: pick_place
  name: move-cube-6
  object: cube-6
  goal:
    xyz: [0.12, 0.15, 0.03]
- type: pick_place
  name: move-cube-7
  object: cube-7
  goal:
    xyz: [0.0, 0.27, 0.03]

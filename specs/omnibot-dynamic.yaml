# yaml-language-server: $schema=../docs/spec.schema.json
# The paper's first case: an omnidirectional robot crosses [0,7]^2 while obstacles oscillate
# horizontally and vertically across the straight path from S to T.
version: 1
name: omnibot-dynamic
description: >-
  Omnidirectional robot, workspace [0,7]^2, S = B([1.5,1.5], 0.25), T = B([5.5,5.5], 0.25),
  t_c = 10 s, three obstacles oscillating across the diagonal.
task:
  horizon: 10.0
  workspace:
    box: {lower: [0, 0], upper: [7, 7]}
  start: {center: [1.5, 1.5], radius: 0.25}
  target: {center: [5.5, 5.5], radius: 0.25}
  min_radius: 0.1
  obstacles:
    - name: horizontal-1
      ball: {center: [2.6, 2.6], radius: 0.45}
      motion:
        oscillate: {axis: 0, amplitude: 1.0, period: 6.0, phase: 0.0}
    - name: vertical-1
      ball: {center: [3.6, 3.6], radius: 0.45}
      motion:
        oscillate: {axis: 1, amplitude: 1.0, period: 5.0, phase: 1.0}
    - name: horizontal-2
      ball: {center: [4.6, 4.6], radius: 0.45}
      motion:
        oscillate: {axis: 0, amplitude: 1.0, period: 4.0, phase: 2.0}
system:
  plant: omnidirectional_robot
  disturbance: {kind: sinusoid, bound: 0.1}

# yaml-language-server: $schema=../docs/spec.schema.json
# The paper's second case: a quadrotor (as a double integrator) crosses [0,10]^3 past static
# obstacles that block the straight path from S to T.
version: 1
name: quadrotor-static
description: >-
  Quadrotor as a double integrator, workspace [0,10]^3, S = B([1,1,1], 0.8),
  T = B([8,8,8], 0.8), t_c = 10 s, static obstacles on the diagonal.
task:
  horizon: 10.0
  workspace:
    box: {lower: [0, 0, 0], upper: [10, 10, 10]}
  start: {center: [1, 1, 1], radius: 0.8}
  target: {center: [8, 8, 8], radius: 0.8}
  min_radius: 0.3
  obstacles:
    - name: sphere
      ball: {center: [4.5, 4.5, 4.5], radius: 1.2}
    - name: pillar
      box: {lower: [2.3, 2.3, 0], upper: [3.0, 3.0, 6.0]}
    - name: slab
      box: {lower: [5.8, 5.8, 5.5], upper: [6.8, 6.8, 7.0]}
system:
  plant: double_integrator
  disturbance: {kind: sinusoid, bound: 0.1}

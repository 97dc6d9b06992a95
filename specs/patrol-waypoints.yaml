# yaml-language-server: $schema=../docs/spec.schema.json
# A round arena patrolled by a guard that follows waypoints across the straight path;
# the plant is a nonlinear pure-feedback system of order 2.
version: 1
name: patrol-waypoints
description: >-
  Nonlinear pure-feedback plant in a ball workspace; a guard patrols waypoints across the path
  and a static pillar blocks the diagonal.
task:
  horizon: 10.0
  workspace:
    ball: {center: [0, 0], radius: 5}
  start: {center: [-3, -1], radius: 0.3}
  target: {center: [3, 1], radius: 0.3}
  min_radius: 0.15
  obstacles:
    - name: pillar
      ball: {center: [0, 0], radius: 0.8}
    - name: guard
      ball: {center: [1.8, -1.5], radius: 0.4}
      motion:
        waypoints:
          times: [0, 4, 7, 10]
          offsets: [[0, 0], [0, 2.5], [0, 2.5], [0, 0]]
system:
  plant: nonlinear_pure_feedback
  disturbance: {kind: constant, bound: 0.05}

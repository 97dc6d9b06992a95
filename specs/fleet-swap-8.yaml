# yaml-language-server: $schema=../docs/spec.schema.json
# Eight robots on a circle of radius 8 swap to the antipodal points: every straight line runs
# through the centre at the same time, so the tubes must steer around each other (issue 17).
version: 1
name: fleet-swap-8
description: >-
  Fleet of 8 single integrators, workspace [-10,10]^2, agent k starts at
  8 (cos 2 pi k/8, sin 2 pi k/8) (radius 0.3) and reaches the antipodal point (radius 1.2) by
  t_c = 12 s, every pair of tubes disjoint at every instant.
task:
  horizon: 12.0
  workspace:
    box: {lower: [-10, -10], upper: [10, 10]}
  min_radius: 0.1
  separation: 0.0
  agents:
    - {name: a0, start: {center: [8, 0], radius: 0.3}, target: {center: [-8, 0], radius: 1.2}}
    - {name: a1, start: {center: [5.657, 5.657], radius: 0.3}, target: {center: [-5.657, -5.657], radius: 1.2}}
    - {name: a2, start: {center: [0, 8], radius: 0.3}, target: {center: [0, -8], radius: 1.2}}
    - {name: a3, start: {center: [-5.657, 5.657], radius: 0.3}, target: {center: [5.657, -5.657], radius: 1.2}}
    - {name: a4, start: {center: [-8, 0], radius: 0.3}, target: {center: [8, 0], radius: 1.2}}
    - {name: a5, start: {center: [-5.657, -5.657], radius: 0.3}, target: {center: [5.657, 5.657], radius: 1.2}}
    - {name: a6, start: {center: [0, -8], radius: 0.3}, target: {center: [0, 8], radius: 1.2}}
    - {name: a7, start: {center: [5.657, -5.657], radius: 0.3}, target: {center: [-5.657, 5.657], radius: 1.2}}
system:
  plant: single_integrator

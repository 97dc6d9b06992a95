# yaml-language-server: $schema=../docs/spec.schema.json
# A warehouse aisle: box shelves leave a narrow passage, and a cart drives across it.
version: 1
name: warehouse-boxes
description: >-
  Single integrator in a 2-D box workspace; two shelves (boxes) leave a 0.9 m passage on the
  straight path, and a cart (a box moving linearly) crosses the aisle.
task:
  horizon: 8.0
  workspace:
    box: {lower: [0, 0], upper: [10, 4]}
  start: {center: [1.0, 2.0], radius: 0.3}
  target: {center: [9.0, 2.0], radius: 0.3}
  min_radius: 0.1
  obstacles:
    - name: shelf-south
      box: {lower: [4.0, 0.0], upper: [6.0, 1.3]}
    - name: shelf-north
      box: {lower: [4.0, 2.2], upper: [6.0, 4.0]}
    - name: cart
      box: {lower: [7.0, 3.0], upper: [7.6, 3.6]}
      motion:
        linear: {velocity: [0.0, -0.2]}
system:
  plant: single_integrator
  disturbance: {kind: uniform, bound: 0.1}

version: 1
task:
  horizon: 10.0
  workspace:
    box: {lower: [0, 0], upper: [7, 7]}
  start: {center: [1.5, 1.5], radius: 0.25}
  target: {center: [5.5, 5.5], radius: 0.25}
  min_radius: 0.1
  obstacles:
    - name: pillar
      ball: {center: [3.5, 3.5], radius: 0.5}
controller:
  funnel: {p: 0.5, q: 1.0}
system:
  plant: single_integrator

version: 1
system:
  plant: single_integrator

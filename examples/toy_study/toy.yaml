# The toy study (examples/toy_study): random search towards a target, 3 repetitions.
name: toy_demo
seed: 7
toy:
  dimensions: 4
  evaluations: 60
  repetitions: 3

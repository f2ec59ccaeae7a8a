# Seed 001's foraging task with a Thymio II instead of the e-puck (7 IR sensors -> 10 network inputs):
# one config switch. Everything else as seed001_foraging.yaml (sources there).
name: seed001_foraging_thymio
robot: thymio
robots: 1
evaluations: 20000
seed: 0
repetitions: 20
timing:
  control_period: 0.1
  recovery_steps: 0
  evaluation_steps: 1000
world:
  backend: planar
  arena: forage
  robot: thymio
  sensor_period: 0.1
  separate_arenas: true
task:
  name: foraging
  robot: thymio               # tasks/foraging.py: 7 IR + carrying, puck, nest = 10 inputs
  pucks: 5
  steps: 1000
  max_fitness: 12.0
learning:
  type: neat
  population_size: 60

# Seed 000, setup 1: lifetime learning without evolution, 6 robots with all sensors active, 200 evaluations each.
# Individual learning only.
# Parameters not listed take the seed's table (see thymio_adapt/config.py).
name: seed000_learning_il
robots: 6
evaluations: 200
repetitions: 10
seed: 0
social:
  enabled: false        # individual learning only
evolution:
  enabled: false

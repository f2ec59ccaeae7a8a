# Seed 000, setup 1: lifetime learning without evolution, 6 robots with all sensors active, 200 evaluations each.
# Individual + social learning, memome broadcast threshold 0 %.
# Parameters not listed take the seed's table (see thymio_adapt/config.py).
name: seed000_learning_sl0
robots: 6
evaluations: 200
repetitions: 10
seed: 0
social:
  enabled: true
  threshold: 0.0        # broadcast memomes above 0 % of the maximum fitness
evolution:
  enabled: false

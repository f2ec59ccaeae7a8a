# Seed 000, setup 2: evolution of the active-sensor layout, 8 generations x lifetime 100 (800 evaluations) on 6 robots.
# Individual learning only.
# Parameters not listed take the seed's table (see thymio_adapt/config.py).
name: seed000_evolution_il
robots: 6
evaluations: 800
repetitions: 10
seed: 0
social:
  enabled: false        # individual learning only
evolution:
  enabled: true
  lifetime: 100

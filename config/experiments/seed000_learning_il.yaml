# Seed 000, setup 1: lifetime learning without evolution, 6 robots with all sensors active, 200 evaluations each.
# Individual learning only.
# Parameters not listed take the seed's table (`thymio-adapt config NAME` prints them all).
# Rules the paper leaves open follow the seed's original code (see the field descriptions):
# full stores ignore arrivals, both stores emptied on a new genome, tournament with replacement,
# sigma updated after social steps, s_rot = |l-r|/300, an individual's first evaluation outside
# its lifetime (learning: 1 + 200, evolution: 8 x (1 + 100) evaluations), and each robot takes the
# broadcasts of one instant in its own seeded random order.
name: seed000_learning_il
robots: 6
evaluations: 200
repetitions: 10
seed: 0
social:
  enabled: false        # individual learning only
evolution:
  enabled: false

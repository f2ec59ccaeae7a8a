# Seed 000, setup 2: evolution of the active-sensor layout, 8 generations x lifetime 100 (800 evaluations) on 6 robots.
# Individual + social learning, memome broadcast threshold 30 %.
# Parameters not listed take the seed's table (`thymio-adapt config NAME` prints them all).
# Rules the paper leaves open follow the seed's original code (see the field descriptions):
# full stores ignore arrivals, both stores emptied on a new genome, tournament with replacement,
# sigma updated after social steps, s_rot = |l-r|/300, an individual's first evaluation outside
# its lifetime (learning: 1 + 200, evolution: 8 x (1 + 100) evaluations), and each robot takes the
# broadcasts of one instant in its own seeded random order.
name: seed000_evolution_sl30
robots: 6
evaluations: 800
repetitions: 10
seed: 0
social:
  enabled: true
  threshold: 0.3        # broadcast memomes above 30 % of the maximum fitness
evolution:
  enabled: true
  lifetime: 100

# Seed 002 (DLES), Sec. V-A: variant evolution_only in the amphitheatre arena, the paper's Table I budget
# (50 x 10 outer, 25 x 10 inner = 125 500 evaluations for the learning variants, 500 without learning).
# Fields not listed take the defaults of thymio_adapt/studies/seed002/config.py, where each number's source is named.
name: seed002_amphitheatre_evolution_only
seed: 0
repetitions: 20          # P Sec. V: 20 replicates
dles:
  variant: evolution_only
  arena: amphitheatre
  budget:                # P Table I
    outer_population: 50
    outer_generations: 10
    inner_population: 25
    inner_generations: 10

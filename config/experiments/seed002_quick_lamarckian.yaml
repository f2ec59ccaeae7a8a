# Seed 002 (DLES), quick look: variant lamarckian in the escape amphitheatre with a reduced budget
# (OURS, chosen by measurement so that the seed002_quick study, 3 variants x 3 repetitions =
# 3 744 evaluations of 30 s, finishes within 15 minutes on 2 cores with --jobs 2, at about
# 3 evaluations/s per core). Physics and everything else as in the full experiments.
name: seed002_quick_lamarckian
seed: 0
repetitions: 3
dles:
  variant: lamarckian
  arena: escape_amphitheatre
  budget:
    outer_population: 8     # Table I: 50
    outer_generations: 4    # Table I: 10
    inner_population: 6     # Table I: 25
    inner_generations: 3    # Table I: 10

# Seed 002 (DLES), quick look at Fig. 7/8 in the escape amphitheatre: the three variants with a reduced
# budget (8 x 4 outer, 6 x 3 inner, 3 repetitions each; <= 15 min on 2 cores:
#   thymio-adapt run seed002_quick --jobs 2
name: seed002_quick
experiments:
  - ../experiments/seed002_quick_evolution_only.yaml
  - ../experiments/seed002_quick_baldwinian.yaml
  - ../experiments/seed002_quick_lamarckian.yaml

# Seed 002 (DLES), Fig. 7/8: the three variants in the amphitheatre arena (Table I budget, 20 replicates each).
name: seed002_amphitheatre
experiments:
  - ../experiments/seed002_amphitheatre_evolution_only.yaml
  - ../experiments/seed002_amphitheatre_baldwinian.yaml
  - ../experiments/seed002_amphitheatre_lamarckian.yaml

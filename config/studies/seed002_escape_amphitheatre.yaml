# Seed 002 (DLES), Fig. 7/8: the three variants in the escape amphitheatre arena (Table I budget, 20 replicates each).
name: seed002_escape_amphitheatre
experiments:
  - ../experiments/seed002_escape_amphitheatre_evolution_only.yaml
  - ../experiments/seed002_escape_amphitheatre_baldwinian.yaml
  - ../experiments/seed002_escape_amphitheatre_lamarckian.yaml

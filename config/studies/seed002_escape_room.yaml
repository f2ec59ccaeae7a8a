# Seed 002 (DLES), Fig. 7/8: the three variants in the escape room arena (Table I budget, 20 replicates each).
name: seed002_escape_room
experiments:
  - ../experiments/seed002_escape_room_evolution_only.yaml
  - ../experiments/seed002_escape_room_baldwinian.yaml
  - ../experiments/seed002_escape_room_lamarckian.yaml

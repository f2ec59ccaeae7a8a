# Seed 000, research question 1: social learning with identical sensory layouts (Fig. 6/7).
name: seed000_learning
experiments:
  - ../experiments/seed000_learning_il.yaml
  - ../experiments/seed000_learning_sl0.yaml
  - ../experiments/seed000_learning_sl30.yaml
  - ../experiments/seed000_learning_sl75.yaml

# Seed 000, research questions 2 and 3: social learning with evolving sensory layouts (Fig. 8-10).
name: seed000_evolution
experiments:
  - ../experiments/seed000_evolution_il.yaml
  - ../experiments/seed000_evolution_sl0.yaml
  - ../experiments/seed000_evolution_sl30.yaml
  - ../experiments/seed000_evolution_sl75.yaml
  - ../experiments/seed000_evolution_neutral.yaml

# Seed 002 (DLES), Sec. V-C / Fig. 13-16: the five budgets of Table II (Lamarckian, escape amphitheatre,
# 5 replicates each). Setup 1 is the baseline; each other setup doubles one budget parameter.
name: seed002_ablation
experiments:
  - ../experiments/seed002_ablation_setup1.yaml
  - ../experiments/seed002_ablation_setup2.yaml
  - ../experiments/seed002_ablation_setup3.yaml
  - ../experiments/seed002_ablation_setup4.yaml
  - ../experiments/seed002_ablation_setup5.yaml

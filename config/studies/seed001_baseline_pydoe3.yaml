# Seed 001's baseline (as seed001_baseline) on our own design of experiments instead of the paper's:
# 50 configurations, D-optimal for main effects plus squares, made with pyDOE3
# (config/seed001/design_pydoe3.csv, tools/make_seed001_design.py); 1 robot, 20 runs each,
# 20 000 evaluations per run. Its config ids are not the paper's.
# thymio-adapt run seed001_baseline_pydoe3  ->  runs/seed001_baseline_pydoe3
name: seed001_baseline_pydoe3
base: ../experiments/seed001_foraging.yaml
design: ../seed001/design_pydoe3.csv
configurations: all
robots: [1]
repetitions: 20

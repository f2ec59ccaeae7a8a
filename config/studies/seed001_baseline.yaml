# Seed 001 (Heinerman, Haasdijk & Eiben 2019), sec. 4-5.1: the baseline -- the 50 configurations of
# the paper's own design of experiments (config/seed001/design_paper.csv: Parameter_setting1..50 of
# the original's EvolutionAutomator/forage.conf, tools/make_seed001_paper_design.py), one robot
# learning individually, 20 replicate runs each (seeds 0..19), 20 000 evaluations per run.
# Our pyDOE3 design instead: seed001_baseline_pydoe3.
# thymio-adapt run seed001_baseline  ->  runs/seed001_baseline (summary.json holds the ranking)
name: seed001_baseline
base: ../experiments/seed001_foraging.yaml
design: ../seed001/design_paper.csv
configurations: all
robots: [1]
repetitions: 20

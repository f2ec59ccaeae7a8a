# Seed 001, a small look at the whole pipeline (<= 10 minutes with --jobs 2 on a 2-core machine):
# 4 configurations of the design (one-robot population sizes 20, 60, 100, 20), 1 robot and 4 robots
# (robot-to-robot learning), 10 runs each, 4 000 evaluations per run (the paper: 20 000) -- the same
# table as the full study (SRR, PFR, LSI per configuration and group size in summary.json).
# thymio-adapt run seed001_quick --jobs 2
name: seed001_quick
base: ../experiments/seed001_foraging.yaml
design: ../seed001/design.csv
configurations: [1, 3, 8, 10]
robots: [1, 4]
repetitions: 10
set: [evaluations=4000]

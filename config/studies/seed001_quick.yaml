# Seed 001, a small look at the whole pipeline (<= 10 minutes with --jobs 2 on a 2-core machine):
# 4 configurations of the paper's design (config/seed001/design_paper.csv: Parameter_setting 1, 2,
# 3, 10 -- one-robot population sizes 60, 100, 20, 20; copyBest/keepBestEver all four ways),
# 1 robot and 4 robots (robot-to-robot learning), 10 runs each, 4 000 evaluations per run (the
# paper: 20 000) -- the same table as the full study (SRR, PFR, LSI per configuration and group
# size in summary.json).
# thymio-adapt run seed001_quick --jobs 2
name: seed001_quick
base: ../experiments/seed001_foraging.yaml
design: ../seed001/design_paper.csv
configurations: [1, 2, 3, 10]
robots: [1, 4]
repetitions: 10
set: [evaluations=4000]

# Seed 001, sec. 4 and 5.2-5.3: robot-to-robot learning with 2 and 4 robots for the best 10
# (ranks 1-10) and the median 10 (ranks 21-30) configurations of the baseline's ranking, 20 runs each.
# Reads the ranking from the baseline study's summary.json (default runs/seed001_baseline, or
# --baseline DIR); the analysis compares with the baseline's 1-robot runs (SRR, PFR, LSI, Figs. 3-5).
name: seed001_robot_to_robot
base: ../experiments/seed001_foraging.yaml
design: ../seed001/design_paper.csv
configurations:
  ranking: seed001_baseline
  ranks: [[1, 10], [21, 30]]
robots: [2, 4]
repetitions: 20

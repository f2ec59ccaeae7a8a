# Seed 002 (DLES), Sec. V-C ablation, Table II setup 1: baseline (Table I).
# Lamarckian variant in the escape amphitheatre (P: the most difficult arena), 5 replicates (P).
name: seed002_ablation_setup1
seed: 0
repetitions: 5           # P Sec. V-C: five replicates per setup
dles:
  variant: lamarckian
  arena: escape_amphitheatre
  budget:                # P Table II, setup 1
    outer_population: 50
    outer_generations: 10
    inner_population: 25
    inner_generations: 10

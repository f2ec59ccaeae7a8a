# Seed 002 (DLES), Sec. V-C ablation, Table II setup 2: outer population doubled.
# Lamarckian variant in the escape amphitheatre (P: the most difficult arena), 5 replicates (P).
name: seed002_ablation_setup2
seed: 0
repetitions: 5           # P Sec. V-C: five replicates per setup
dles:
  variant: lamarckian
  arena: escape_amphitheatre
  budget:                # P Table II, setup 2
    outer_population: 100
    outer_generations: 10
    inner_population: 25
    inner_generations: 10

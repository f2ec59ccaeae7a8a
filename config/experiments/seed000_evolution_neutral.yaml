# Seed 000, setup 2, neutral control: evolution without selection.
# Everything as seed000_evolution_sl0 except the tournament: one genome drawn, so the winner is a
# random stored genome whatever its fitness. Under random selection the genome process does not
# depend on learning (every counted evaluation broadcasts the genome, whatever the fitness or the
# memome threshold), so this one control serves all four variants: a trend the variants share
# with it comes from mutation, crossover and drift, not from selection.
name: seed000_evolution_neutral
robots: 6
evaluations: 800
repetitions: 10
seed: 0
social:
  enabled: true
  threshold: 0.0
evolution:
  enabled: true
  lifetime: 100
  tournament_size: 1    # the winner is drawn at random: no selection

"""
Seed 001: the importance of parameter settings on the benefits of robot-to-robot learning.

Robot-to-robot learning is social learning between robots: 1, 2 or 4 robots each evolve a NEAT
population on foraging and, by Algorithm 1 of the paper, send their best genome to the others,
which take it into their populations. 50 parameter settings; success rate (SR), performance at the
end (PF) and learning speed (LS) compare social with individual learning. The NEAT learner itself
is the core (:mod:`thymio_adapt.adapt.neat`).
"""

"""
Seed 000: evolution, individual learning and social learning in a swarm of real robots.

Six Thymio II robots adapt on-line: the sensory layout is a *genome* (inherited, evolved by
tournaments over the genomes the robots broadcast), the controller a *memome* (learned: a (1+1)
evolution strategy on a perceptron's weights, and social learning that recombines memomes received
from the other robots). The engine itself is the core (:mod:`thymio_adapt.adapt`); this package
holds the study's batch plug-in.
"""

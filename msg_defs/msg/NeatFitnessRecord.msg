# Seed 001: one finished evaluation of one NEAT individual by one robot (published on
# /<robot>/fitness). Robot-to-robot learning: Algorithm 1 of Heinerman et al. 2019.
builtin_interfaces/Time stamp   # sim time at the end of the evaluation
string robot                    # robot name, e.g. epuck_0
uint32 evaluation               # 0-based index of this evaluation in the robot's run
uint32 generation               # 0-based NEAT generation of the robot
uint32 individual               # 0-based index in the generation's evaluation order
int64 genome_key                # neat-python genome key (unique within the robot's population)
float64 fitness                 # pucks delivered in this evaluation
uint32 nodes                    # node genes (outputs + hidden)
uint32 connections              # enabled connection genes
int32 species                   # species id in the robot's population (-1: none)
bool received                   # the individual entered the population from another robot
float64 max_fitness             # reference maximum (the seed's maximum observed fitness, 12)
uint32 rejected_messages        # received genomes this robot has rejected so far

# Seed 002 (DLES): one evaluation of one controller on one body (published on /dles/evaluation).
# The outer loop's own evaluation of an individual has inner_generation = -1 (OUTER); the inner
# (learning) loop's evaluations have inner_generation 0 .. inner_generations-1.
int32 OUTER=-1

builtin_interfaces/Time stamp   # logical clock of the run: sequence * 1 ms (bags); wall time (ROS node)
string experiment               # experiment (variant) name, e.g. seed002_escape_amphitheatre_lamarckian
string variant                  # evolution_only | baldwinian | lamarckian
uint32 sequence                 # 0-based index of this record in the run's record stream
uint32 outer_generation         # 0-based outer (evolution) generation
uint32 individual               # 0-based index in the outer population (genome keys sorted)
int32 inner_generation          # 0-based learning generation, or OUTER
float64 fitness                 # paper eq. (1): 1 - d/d_max, 0 when d >= d_max
uint8[4] descriptor             # [wheels, sensors, joints, casters], each 0..16
string code                     # the descriptor as 4 base-17 digits, e.g. 014A
string reason                   # ok | no_actuators (why the body scored what it did)

# Seed 002 (DLES): the end of one outer generation (published on /dles/generation_best).
builtin_interfaces/Time stamp   # as in DlesEvaluation
string experiment
string variant
uint32 sequence                 # index in the run's record stream (shared with DlesEvaluation)
uint32 outer_generation
uint32 individual               # index of the generation's best individual
float64 fitness                 # its assigned fitness (learned fitness for the learning variants)
uint8[4] descriptor             # its [wheels, sensors, joints, casters]
string code
string genome_json              # its genome (body and controller CPPN) as JSON (adapt/dles_genome dual_to_dict)
float64 diversity               # paper eq. (2): distinct descriptors / 17^4 in this generation
float64 mean_fitness            # mean assigned fitness of the population
string[] reason_names           # body outcomes counted this generation (ok, no_actuators, ...)
uint32[] reason_counts
uint32 overwritten              # Lamarckian: controllers replaced by learned ones this generation

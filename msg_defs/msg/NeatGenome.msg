# Seed 001: one NEAT genome handed from one robot to another (published on /swarm/neat_genome),
# with the outcome of Algorithm 1 at the receiver: it replaces the receiver's worst individual
# only if it is strictly fitter. Genes as parallel arrays (serialize.genome_to_dict order).
builtin_interfaces/Time stamp   # sim time at the end of the generation
string sender                   # robot whose best individual this is
string receiver                 # robot that received it ("" for an offer not yet taken)
uint32 generation               # 0-based generation both robots have just evaluated
float64 fitness                 # the sender's measured fitness of this individual
float64 replaced_fitness        # the receiver's worst fitness it was compared with
bool accepted                   # the receiver's worst was replaced
string reason                   # reject code when the genome failed validation, else ""
int64 genome_key                # the sender's genome key
int64[] node_keys               # node genes: outputs 0..n_out-1, hidden nodes (registry ids)
float64[] node_bias
float64[] node_response
string[] node_activation
string[] node_aggregation
int64[] conn_in                 # connection genes: input pins are -1..-n_in
int64[] conn_out
int64[] conn_innovation         # the sender's innovation numbers (the receiver numbers its own)
float64[] conn_weight
bool[] conn_enabled
int64[] chromosome              # NEAT4J gene order after the pins: c >= 0 connection c, -1-n node n

# Genome broadcast (seed 000, sec. III-F): sent after every evaluation, with the fitness
# of the sender's current memome. Receivers keep it in their genome store.
builtin_interfaces/Time stamp
string sender              # robot name, e.g. thymio_0
uint32 generation          # sender's generation (0-based)
uint32 evaluation          # sender's evaluation index that produced this broadcast (0-based)
bool[] active_sensors      # 7 entries, Thymio prox.horizontal order:
                           # left, center_left, center, center_right, right, rear_left, rear_right
float64 fitness            # fitness of the sender's current memome (raw, not normalised)

# Memome broadcast (seed 000, sec. III-F): the sender's current controller weights, sent after
# an evaluation when its fitness exceeds the broadcast threshold. Receivers push it on their
# LIFO memome store.
builtin_interfaces/Time stamp
string sender              # robot name, e.g. thymio_0
uint32 generation
uint32 evaluation
bool[] active_sensors      # the sender's genome (7 entries): which weights it actually learned
float64[] weights          # 16 entries: 0-6 sensors -> left motor, 7 left bias,
                           #             8-14 sensors -> right motor, 15 right bias
float64 fitness            # fitness of these weights on the sender (raw)

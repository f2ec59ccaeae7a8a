# A simulated robot's answer to one lock-step tick (its HAL -> the arena, <robot>/sim/wheels):
# the wheel speed targets for that tick, in Thymio speed units, and how many swarm broadcasts
# the robot has sent so far (the arena sums them into the next ArenaTick: a robot takes in the
# broadcasts of an instant only once it has heard that many, so a run does not depend on timing).
builtin_interfaces/Time stamp
uint64 tick
float64 left
float64 right
uint64 broadcasts

# One lock-step tick of the simulated arena (arena node -> the HAL nodes of simulated robots):
# every robot's raw proximity readings at the start of the tick. Each HAL answers with its
# robot's SimWheels for the same tick on <robot>/sim/wheels.
builtin_interfaces/Time stamp
uint64 tick
uint64 broadcasts          # swarm broadcasts the robots had sent when they answered the last tick
string[] robots            # robot names; row i of proximity belongs to robots[i]
float64[] proximity        # len(robots) x 7 raw values, row-major, Proximity.msg sensor order

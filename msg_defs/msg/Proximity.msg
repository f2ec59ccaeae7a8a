# Raw Thymio prox.horizontal readings of one control step, published by the HAL node.
builtin_interfaces/Time stamp
uint64 tick                # control step index (the simulated arena's lock-step tick; a counter on a real robot)
float64[] values           # 7 raw values, 0 ... ~4500 (higher = nearer), order:
                           # left, center_left, center, center_right, right, rear_left, rear_right
uint64 broadcasts          # simulated robot: swarm broadcasts sent before this tick (the arena's
                           # ArenaTick.broadcasts, for the engine's delivery barrier); 0 on a real robot

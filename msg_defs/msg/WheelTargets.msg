# Direct wheel speed targets for one control step, in Thymio speed units (-500 ... 500;
# 1 mm/s is about 2.93 units).
builtin_interfaces/Time stamp
uint64 tick                # the control step this command answers (lock-step simulation)
float64 left
float64 right
uint64 broadcasts          # simulated robot: swarm broadcasts its engine has sent so far (the
                           # delivery barrier, passed on in SimWheels); 0 from other controllers

# One record per finished evaluation of one robot.
uint8 INITIAL=0            # first evaluation of a fresh memome (start, or a new genome)
uint8 INDIVIDUAL=1         # (1+1)-ES challenger
uint8 SOCIAL=2             # challenger recombined from a received memome
uint8 REEVALUATION=3       # the current memome evaluated again (0.8 old + 0.2 new)

builtin_interfaces/Time stamp
string robot
uint32 evaluation          # 0-based index of this evaluation in the robot's run
uint32 generation          # 0-based generation (individual) of the robot
uint32 age                 # evaluations of the current individual, including this one
bool[] active_sensors      # genome used in this evaluation (7 entries)
uint8 step_kind            # one of the constants above
float64 fitness            # fitness measured in this evaluation (raw)
float64 current_fitness    # fitness of the current memome after this evaluation's update
bool accepted              # challenger replaced the current memome (false for INITIAL/REEVALUATION)
float64 sigma              # ES mutation step size after the update
float64 max_fitness        # theoretical maximum, for normalisation
uint32 rejected_messages   # broadcasts this robot has rejected so far (malformed or hostile)
string source_robot        # SOCIAL: the robot whose memome was recombined (empty otherwise)
int32 source_evaluation    # SOCIAL: that robot's evaluation the memome was sent after (-1 otherwise)

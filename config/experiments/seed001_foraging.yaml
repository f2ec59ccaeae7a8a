# Seed 001 (Heinerman, Haasdijk & Eiben 2019): one robot learning foraging on-line with NEAT.
# The base every seed-001 run starts from; the studies set learning.* from a design of experiments
# (config/seed001/design_paper.csv, the paper's own) and robots to 1, 2 or 4. Sources: P = the paper,
# C = the original code (ci-group/ECAL_SocialLearning), O = our choice.
name: seed001_foraging
robot: epuck                  # P sec. 3.1: e-puck, 8 IR sensors (task.robot: thymio is the 7-sensor variant)
robots: 1                     # P sec. 4: 1 robot (baseline); 2 and 4 with robot-to-robot learning
evaluations: 20000            # P sec. 4: 20 000 evaluations per RUN (all robots together; seed 000 counts per robot)
seed: 0
repetitions: 20               # P sec. 4: 20 replicate runs
timing:
  control_period: 0.1         # C: JBotSim Simulator timeDelta 0.1 s
  recovery_steps: 0           # P sec. 3.2: on-line, no recovery period (wall rule instead)
  evaluation_steps: 1000      # P sec. 3.1: 1000 time steps (= task.steps)
world:
  backend: planar             # 2-D kinematic world (JBotEvolver is 2-D), numba-compiled
  arena: forage               # task.* rebuilds it: 4 x 4 m square (C: Environment.java), nest in the centre
  robot: epuck
  sensor_period: 0.1          # sensors every control step (C: JBotSim updates sensors every step)
  separate_arenas: true       # P sec. 3.3/4: every robot in its own arena
task:
  name: foraging              # every number of this section and its source: tasks/foraging.py
  robot: epuck
  pucks: 5                    # P sec. 3.1
  steps: 1000                 # P sec. 3.1
  body_radius: 0.05            # C: JBotSim Robot.java default radius (forage.conf sets none; P: '7 cm'),
                              # wheels one diameter (0.1 m) apart (DifferentialDriveRobot.java:37)
  max_fitness: 12.0           # P sec. 2: maximum observed fitness (good = 75 % of the observed maximum)
learning:
  type: neat                  # NEAT per robot (neat-python + the seed's plug-ins, adapt/neat/)
  # the 21 parameters of the paper's appendix; these are the mid levels (copy_best, keep_best_ever
  # as C forage.conf); a study overrides them with a row of the design
  population_size: 60

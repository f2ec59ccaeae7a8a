# ROS 2 parameters of every thymio_adapt node for experiment seed000_learning_sl75
/**:
  ros__parameters:
    name: seed000_learning_sl75
    robots: 6
    evaluations: 200
    seed: 0
    repetitions: 10
    robot: thymio
    timing:
      control_period: 0.05
      recovery_steps: 30
      evaluation_steps: 175
      clocks: lockstep
      clock_jitter: 0.05
    controller:
      max_speed: 300.0
      weight_range: 4.0
      sensor_offset: 2250.0
      sensor_scale: 2250.0
      type: perceptron
    learning:
      sigma_initial: 1.0
      sigma_min: 0.01
      sigma_max: 4.0
      reevaluation_rate: 0.2
      reevaluation_weight: 0.8
      sigma_after_social: true
      type: es
    social:
      enabled: true
      rate: 0.3
      threshold: 0.75
      store_size: 20
      full_store: ignore_new
      inbox_read: half_drain
      message_loss: 0.0
      delivery_order: random
    evolution:
      enabled: false
      lifetime: 100
      inactive_chance: 0.3
      tournament_size: 2
      mutation_rate: 0.05
      store_size: 5
      genome_store: current_generation
      full_store: ignore_new
      tournament_replacement: true
      empty_store: random_genome
      clear_memome_store: true
      boundary_genomes: new_store
      initial_evaluation: uncounted
      genome: sensor_mask
      inheritance: none
    task:
      name: obstacle_avoidance
      max_fitness: 105000.0
      sensor_max: 4500.0
      rotation_divisor: max_speed
    world:
      backend: pybullet
      arena: seed000
      physics_substeps: 2
      sensor_period: 0.1
      sensing: analytic
      ir_noise_sd: 10.0
      wheel_gain_sd: 0.0
      ir_gain_sd: 0.0
      body_shape: sphere

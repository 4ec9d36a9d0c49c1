task:
  version: 2
  name: olaf_walk
  kind: walk
  episode_length_s: 20.0
  sim: {num_envs: 8192, num_envs_cpu: 64, device: 'cuda:0', backend: auto, threads: null,
    decimation: 12, nconmax: null, njmax: null, seed: 1, reset_by_mask: null, compile: false,
    cuda_graph: true, inertia_constants_every: 24, reset_pool_every: 0, solver_iterations: null,
    solver_ls_iterations: null}
  terrain: {kind: flat, roughness_m: 0.02, bump_size_m: 0.4, size_m: 20.0, resolution_m: 0.05,
    seed: 0}
  reference:
    path_frame: {time_constant: 1.0, max_distance: 0.25, max_yaw: 0.6}
    walk:
      period: 0.72
      double_support: 0.25
      stance_width: null
      step_height: 0.05
      swing_outward: 0.01
      com_height: 0.455
      bob: 0.005
      waddle_roll: 0.07
      lean_per_speed: 0.12
      heel_toe: true
      heel_strike_angle: 0.15
      toe_off_angle: 0.15
      heel_toe_full_speed: 0.25
      front_roll: 0.45
      rear_roll: 0.45
      zmp_travel: 0.02
      zmp_sharpness: 2.0
      dynamics_passes: 2
      vx: [-0.2, -0.1, 0.0, 0.2, 0.4]
      vy: [-0.15, -0.075, 0.0, 0.075, 0.15]
      yaw_rate: [-0.8, -0.4, 0.0, 0.4, 0.8]
      n_phase: 50
    stand:
      roll: [-0.12, -0.06, 0.0, 0.06, 0.12]
      pitch: [-0.2, -0.1, 0.0, 0.12, 0.25]
      yaw: [-0.35, -0.175, 0.0, 0.175, 0.35]
      height: [0.33, 0.35, 0.37, 0.385, 0.4]
    ik: {max_iters: 60, tol: 1.0e-07, damping: 0.0001, pos_tol: 0.002, rot_tol: 0.0174533}
    workers: 2
  commands:
    ranges:
      neck_pitch: [-0.5, 0.3]
      neck_yaw: [-0.8, 0.8]
      neck_roll: [-0.2, 0.2]
      vx: [-0.2, 0.4]
      vy: [-0.15, 0.15]
      yaw_rate: [-0.8, 0.8]
    resample_s: [3.0, 8.0]
    zero_probability: 0.1
    smoothing_s: 0.25
  reset: {joint_pos_noise: 0.03, joint_vel_noise: 0.1, root_vel_noise: 0.05}
  actions: {scale_legs: 0.5, scale_neck: 0.5, clip: 10.0}
  thermal:
    clip: [70.0, 85.0]
    T_max: 80.0
  observations:
    policy:
      terms:
        torso_position_path:
          func: ''
          scale: 1.0
          noise: 0.01
          clip: null
          params: {}
        torso_orientation_path:
          func: ''
          scale: 1.0
          noise: 0.01
          clip: null
          params: {}
        torso_linear_velocity_root:
          func: ''
          scale: 1.0
          noise: 0.05
          clip: null
          params: {}
        torso_angular_velocity_root:
          func: ''
          scale: 1.0
          noise: 0.1
          clip: null
          params: {}
        joint_position:
          func: ''
          scale: 1.0
          noise: 0.01
          clip: null
          params: {}
        joint_velocity:
          func: ''
          scale: 0.1
          noise: 0.5
          clip: null
          params: {}
        previous_actions:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        neck_temperature:
          func: temperature
          scale: 1.0
          noise: 0.07
          clip: null
          params: {joints: neck}
        control_input:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        gait_phase:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
      noise: true
    critic:
      terms:
        torso_position_path:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        torso_orientation_path:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        torso_linear_velocity_root:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        torso_angular_velocity_root:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        joint_position:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        joint_velocity:
          func: ''
          scale: 0.1
          noise: 0.0
          clip: null
          params: {}
        previous_actions:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        neck_temperature:
          func: temperature
          scale: 1.0
          noise: 0.0
          clip: null
          params: {joints: neck}
        control_input:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        friction:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        terrain_heights:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        body_mass_offsets:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        actuator_scales:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        external_force:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        foot_contact:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        foot_height:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        reference_error:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
        gait_phase:
          func: ''
          scale: 1.0
          noise: 0.0
          clip: null
          params: {}
      noise: false
  rewards:
    torso_position_xy:
      weight: 4.0
      func: ''
      params: {}
    torso_orientation:
      weight: 1.5
      func: ''
      params: {}
    linear_velocity_xy:
      weight: 2.5
      func: ''
      params: {}
    linear_velocity_z:
      weight: 1.0
      func: ''
      params: {}
    angular_velocity_xy:
      weight: 0.5
      func: ''
      params: {}
    angular_velocity_z:
      weight: 1.5
      func: ''
      params: {}
    leg_joint_position:
      weight: 15.0
      func: joint_position
      params: {joints: legs}
    neck_joint_position:
      weight: 40.0
      func: joint_position
      params: {joints: neck}
    leg_joint_velocity:
      weight: 0.001
      func: joint_velocity
      params: {joints: legs}
    neck_joint_velocity:
      weight: 0.5
      func: joint_velocity
      params: {joints: neck}
    contact:
      weight: 1.0
      func: ''
      params: {}
    survival:
      weight: 20.0
      func: ''
      params: {}
    joint_torques:
      weight: 0.001
      func: ''
      params: {}
    joint_acceleration:
      weight: 2.5e-06
      func: ''
      params: {}
    leg_action_rate:
      weight: 5.0
      func: action_rate
      params: {joints: legs}
    neck_action_rate:
      weight: 10.0
      func: action_rate
      params: {joints: neck}
    leg_action_acceleration:
      weight: 1.0
      func: action_acceleration
      params: {joints: legs}
    neck_action_acceleration:
      weight: 10.0
      func: action_acceleration
      params: {joints: neck}
    neck_temperature:
      weight: 2.0
      func: temperature_barrier
      params: {joints: neck, gamma: 0.312}
    joint_limits:
      weight: 0.2
      func: ''
      params: {margin: 0.1, gamma: 20.0}
    foot_foot_collision:
      weight: 10.0
      func: ''
      params: {}
    impact_reduction:
      weight: 0.0025
      func: ''
      params: {a_max: 100.0}
  only_positive_rewards: false
  terminations:
    illegal_contact:
      func: ''
      time_out: false
      params: {}
    diverged:
      func: ''
      time_out: false
      params: {}
    time_out:
      func: ''
      time_out: true
      params: {}
  events:
    randomize_friction:
      func: ''
      mode: reset
      interval_s: [10.0, 15.0]
      reset_phase: false
      enabled: true
      params:
        friction: [0.4, 1.2]
    randomize_masses:
      func: ''
      mode: reset
      interval_s: [10.0, 15.0]
      reset_phase: false
      enabled: true
      params: {}
    randomize_actuators:
      func: ''
      mode: reset
      interval_s: [10.0, 15.0]
      reset_phase: false
      enabled: true
      params: {}
    randomize_thermal:
      func: ''
      mode: reset
      interval_s: [10.0, 15.0]
      reset_phase: false
      enabled: true
      params: {}
    initial_temperatures:
      func: ''
      mode: reset
      interval_s: [10.0, 15.0]
      reset_phase: false
      enabled: true
      params: {}
    push_torso:
      func: ''
      mode: interval
      interval_s: [12.0, 15.0]
      reset_phase: false
      enabled: true
      params: {}
    disturbance_forces:
      func: ''
      mode: interval
      interval_s: [1.0, 3.0]
      reset_phase: false
      enabled: true
      params: {}
train:
  task: olaf_walk
  seed: 1
  device: cuda:0
  run_name: ''
  log_root: runs
  resume: runs/olaf_walk/2026-12-24_17-09-14/model_310.pt
  ppo: {num_learning_epochs: 5, num_mini_batches: 4, clip_param: 0.2, gamma: 0.99,
    lam: 0.95, value_loss_coef: 1.0, entropy_coef: 0.0, learning_rate: 0.001, critic_learning_rate: 0.0001,
    max_grad_norm: 1.0, use_clipped_value_loss: true, schedule: adaptive, desired_kl: 0.01,
    normalize_advantage_per_mini_batch: false}
  actor:
    hidden_dims: [512, 512, 512]
    activation: elu
    obs_normalization: true
    init_std: 0.3
  critic:
    hidden_dims: [512, 512, 512]
    activation: elu
    obs_normalization: true
    init_std: 0.3
  runner: {num_steps_per_env: 24, max_iterations: 100000, cpu_max_iterations: 40,
    save_interval: 500, init_at_random_ep_len: true, check_for_nan: true}
  pretrain: {enabled: false, rounds: 4, steps_per_round: 48, gradient_steps: 500,
    batch_size: 4096, learning_rate: 0.001}

# What the standing and walking tasks share. Each task file includes this and its reward set.
episode_length_s: 20.0
# The paper's plain sum r_t. true: r_t = max(r_t, 0) (legged_gym's only_positive_rewards), which
# learns to stand faster but hides every penalty in the steps it floors, the thermal barrier's
# included (docs/studies/2026-12-24-reward-floor.md).
only_positive_rewards: false

sim:
  num_envs: 8192        # the paper's count, on a GPU
  num_envs_cpu: 64      # without a GPU (C MuJoCo): the quick start learns visibly in about a minute
  device: auto
  backend: auto         # warp | mujoco | auto: warp on CUDA, C MuJoCo on the CPU
  threads: null         # C MuJoCo's threads; null: every core this process may use
  decimation: 12        # 600 Hz physics, 50 Hz policy
  nconmax: null         # per-world contact / constraint buffers; null: sized from the model
  njmax: null           # (an overflow raises and names the setting to raise)
  seed: 0               # train.py sets it from its seed (+ rank): sim.seed= matters outside training
  reset_by_mask: null   # null: by mask (no host sync) on CUDA, by index on the CPU
  compile: false        # torch.compile the managers and observations (docs/performance.md)
  cuda_graph: false     # replay the whole step as one CUDA graph (CUDA only; docs/performance.md)

reset:                  # start around the reference at a random phase
  joint_pos_noise: 0.03 # rad
  joint_vel_noise: 0.1  # rad/s
  root_vel_noise: 0.05  # m/s, rad/s

actions:
  scale_legs: 0.5       # rad per unit action around the default pose
  scale_neck: 0.5
  clip: 10.0

thermal:
  clip: [70.0, 85.0]    # paper Table I: temperatures the policy and the rewards see
  T_max: 80.0

terrain:
  kind: flat

observations:
  # The actor: s_t and g_t (paper "Policy"), with sensor noise.
  policy:
    noise: true
    terms:
      torso_position_path: {noise: 0.01}
      torso_orientation_path: {noise: 0.01}
      torso_linear_velocity_root: {noise: 0.05}
      torso_angular_velocity_root: {noise: 0.1}
      joint_position: {noise: 0.01}
      joint_velocity: {noise: 0.5, scale: 0.1}
      previous_actions: {}
      neck_temperature: {func: temperature, params: {joints: neck}, noise: 0.07}  # ~0.5 degC in [-1, 1]
      control_input: {}
  # The critic: the same without noise, plus privileged state (paper "Training": noiseless
  # measurements, friction, terrain heights; we add what else the randomization chose).
  critic:
    noise: false
    terms:
      torso_position_path: {}
      torso_orientation_path: {}
      torso_linear_velocity_root: {}
      torso_angular_velocity_root: {}
      joint_position: {}
      joint_velocity: {scale: 0.1}
      previous_actions: {}
      neck_temperature: {func: temperature, params: {joints: neck}}
      control_input: {}
      friction: {}
      terrain_heights: {}
      body_mass_offsets: {}
      actuator_scales: {}
      external_force: {}
      foot_contact: {}
      foot_height: {}
      reference_error: {}

terminations:
  illegal_contact: {}            # head, torso, upper legs or arms on the ground
  diverged: {}
  time_out: {time_out: true}

events:
  randomize_friction: {mode: reset, params: {friction: [0.4, 1.2]}}
  randomize_masses: {mode: reset}
  randomize_actuators: {mode: reset}
  randomize_thermal: {mode: reset}
  initial_temperatures: {mode: reset}
  push_torso: {mode: interval, interval_s: [12.0, 15.0]}
  disturbance_forces: {mode: interval, interval_s: [1.0, 3.0]}

# The walking policy.
_include_: common.yaml
kind: walk
rewards: {_include_: ../rewards/walk.yaml}
commands:
  # g_t = (neck targets, path velocity vx, vy, yaw rate in the path frame)
  ranges:
    neck_pitch: [-0.5, 0.3]
    neck_yaw: [-0.8, 0.8]
    neck_roll: [-0.2, 0.2]
    vx: [-0.2, 0.4]
    vy: [-0.15, 0.15]
    yaw_rate: [-0.8, 0.8]
  resample_s: [3.0, 8.0]
  zero_probability: 0.1          # stepping in place
  smoothing_s: 0.25              # g_t follows a resampled command (managers/command.py)
observations:
  policy:
    terms:
      gait_phase: {}
  critic:
    terms:
      gait_phase: {}

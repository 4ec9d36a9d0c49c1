# The standing policy (paper: separate standing and walking policies).
_include_: common.yaml
kind: stand
rewards: {_include_: ../rewards/stand.yaml}
commands:
  # g_t = (neck targets, torso roll/pitch/yaw relative to the path frame, torso height)
  ranges:
    neck_pitch: [-0.7, 0.4]      # -0.7: looking up, the thermal experiment's pose (2.9 N m held: docs/robot.md)
    neck_yaw: [-1.0, 1.0]
    neck_roll: [-0.3, 0.3]
    torso_roll: [-0.12, 0.12]    # the reference library's grid (robots/olaf/reference.yaml):
    torso_pitch: [-0.2, 0.25]    # what the asymmetric legs reach with margin to their limits
    torso_yaw: [-0.35, 0.35]
    torso_height: [0.33, 0.40]
  resample_s: [2.0, 6.0]
  smoothing_s: 0.25              # g_t follows a resampled command (managers/command.py)

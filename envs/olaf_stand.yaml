# The standing policy (paper: separate standing and walking policies).
_include_: common.yaml
kind: stand
rewards: {_include_: ../rewards/stand.yaml}
commands:
  # g_t = (neck targets, torso roll/pitch/yaw relative to the path frame, torso height)
  ranges:
    neck_pitch: [-0.7, 0.4]      # -0.7: looking up, the thermal experiment's pose
    neck_yaw: [-1.0, 1.0]
    neck_roll: [-0.3, 0.3]
    torso_roll: [-0.15, 0.15]
    torso_pitch: [-0.2, 0.3]
    torso_yaw: [-0.4, 0.4]
    torso_height: [0.34, 0.41]
  resample_s: [2.0, 6.0]

# Triggered: a wave of the right arm, 3.2 s. The arm rises (pitch up) and slightly forward, waves
# three times (pitch oscillation), and comes down; brows up, mouth a little open, a "hi!" at 0.5 s.
name: wave
mode: absolute
blend_in: 0.25
blend_out: 0.35
interpolation: smooth
events:
  - {time: 0.5, type: audio, name: hi.wav}
channels:
  right_shoulder_pitch: [[0.0, 0.0], [0.6, 1.15], [0.85, 0.85], [1.1, 1.15], [1.35, 0.85], [1.6, 1.15],
                         [1.85, 0.85], [2.1, 1.15], [2.6, 1.0], [3.2, 0.0]]
  right_shoulder_swing: [[0.0, 0.0], [0.6, 0.35], [2.6, 0.35], [3.2, 0.0]]
  eyebrow: [[0.0, 0.0], [0.4, 0.25], [2.6, 0.2], [3.2, 0.0]]
  jaw: [[0.0, 0.0], [0.5, 0.2], [0.7, 0.3], [2.6, 0.15], [3.2, 0.0]]
  neck_roll: [[0.0, 0.0], [0.6, -0.08], [2.6, -0.08], [3.2, 0.0]]
  neck_yaw: [[0.0, 0.0], [0.6, -0.15], [2.6, -0.15], [3.2, 0.0]]

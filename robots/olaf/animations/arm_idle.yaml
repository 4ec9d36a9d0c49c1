# Background: small arm adjustments, the two arms out of step, 9.1 s loop.
name: arm_idle
loop: true
mode: additive
interpolation: smooth
channels:
  left_shoulder_pitch: [[0.0, 0.0], [2.5, 0.08], [5.0, 0.02], [7.0, 0.1], [9.1, 0.0]]
  left_shoulder_swing: [[0.0, 0.0], [3.0, 0.1], [6.5, -0.05], [9.1, 0.0]]
  right_shoulder_pitch: [[0.0, 0.0], [1.5, 0.06], [4.5, 0.12], [7.5, 0.03], [9.1, 0.0]]
  right_shoulder_swing: [[0.0, 0.0], [2.0, -0.08], [5.5, 0.06], [9.1, 0.0]]

# Background: small head adjustments (yaw, nod, tilt), 11.3 s loop.
name: neck_idle
loop: true
mode: additive
interpolation: smooth
channels:
  neck_yaw: [[0.0, 0.0], [2.5, 0.07], [5.5, 0.07], [7.5, -0.06], [11.3, 0.0]]
  neck_pitch: [[0.0, 0.0], [3.0, -0.04], [6.0, 0.02], [9.0, -0.02], [11.3, 0.0]]
  neck_roll: [[0.0, 0.0], [4.0, 0.04], [8.0, -0.03], [11.3, 0.0]]

# Background: eye saccades and blinks. Saccades are quick (60 ms) conjugate jumps between
# fixations held for 0.6-1.8 s; blinks close the lids in 80 ms and open them in 120 ms.
# 7.3 s loop: its period is unrelated to the other idles', so the combination rarely repeats.
name: eye_idle
loop: true
mode: additive
interpolation: linear
channels:
  left_eye_yaw: &yaw [[0.0, 0.0], [1.2, 0.0], [1.26, 0.18], [2.9, 0.18], [2.96, -0.12], [3.6, -0.12],
                      [3.66, 0.05], [5.4, 0.05], [5.46, -0.22], [6.5, -0.22], [6.56, 0.0], [7.3, 0.0]]
  right_eye_yaw: *yaw
  eye_pitch: [[0.0, 0.0], [2.9, 0.0], [2.96, 0.06], [5.4, 0.06], [5.46, -0.04], [6.5, -0.04],
              [6.56, 0.0], [7.3, 0.0]]
  eyelid: [[0.0, 0.0], [2.2, 0.0], [2.28, 1.1], [2.4, 0.0], [5.9, 0.0], [5.98, 1.1], [6.1, 0.0],
           [6.3, 0.0], [6.38, 1.1], [6.5, 0.0], [7.3, 0.0]]

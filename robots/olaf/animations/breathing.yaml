# Background: breathing. A slow rise of the torso with a slight lean, 4 s per breath.
# Additive offsets from the neutral standing pose (walking ignores the posture channels).
name: breathing
loop: true
mode: additive
interpolation: smooth
channels:
  torso_height: [[0.0, 0.0], [1.7, 0.003], [4.0, 0.0]]     # m
  torso_pitch: [[0.0, 0.0], [1.7, -0.012], [4.0, 0.0]]     # rad, chest up on the in-breath
  eyebrow: [[0.0, 0.0], [1.7, 0.02], [4.0, 0.0]]

# Triggered: a spoken line ("Hi, I'm Olaf!"), 2.6 s. The audio starts at 0.15 s; the jaw opens
# on each syllable (about 4 per second) and closes in the pauses, the brows rise, the head tilts
# and the left arm makes a small open gesture.
name: hello
mode: absolute
blend_in: 0.2
blend_out: 0.3
interpolation: smooth
events:
  - {time: 0.15, type: audio, name: hello.wav}
channels:
  jaw: [[0.0, 0.0], [0.15, 0.0], [0.3, 0.35], [0.45, 0.08], [0.6, 0.4], [0.78, 0.1], [0.95, 0.3],
        [1.15, 0.0], [1.4, 0.0], [1.55, 0.45], [1.75, 0.12], [1.95, 0.38], [2.2, 0.05], [2.4, 0.0],
        [2.6, 0.0]]
  eyebrow: [[0.0, 0.0], [0.3, 0.2], [1.2, 0.15], [1.6, 0.25], [2.6, 0.0]]
  neck_roll: [[0.0, 0.0], [0.6, 0.1], [1.8, 0.08], [2.6, 0.0]]
  neck_pitch: [[0.0, 0.0], [0.4, -0.1], [1.5, 0.02], [1.9, -0.08], [2.6, 0.0]]
  left_shoulder_pitch: [[0.0, 0.0], [0.5, 0.45], [1.8, 0.4], [2.6, 0.0]]
  left_shoulder_swing: [[0.0, 0.0], [0.5, 0.35], [1.8, 0.3], [2.6, 0.0]]

# The CI show (a few seconds): stand, say hello, walk a little, stop, wave.
name: short
duration: 7.5
background: [breathing, eye_idle, arm_idle, neck_idle]
script:
  - {time: 0.2, do: play, clip: hello}
  - {time: 0.5, do: stick, right: [0.3, 0.1], ramp: 0.5}     # glance to the right while talking
  - {time: 1.6, do: stick, right: [0.0, 0.0], ramp: 0.5}
  - {time: 2.0, do: walk}
  - {time: 2.2, do: stick, left: [0.0, 0.3], ramp: 0.4}      # vx = 0.12 m/s
  - {time: 3.2, do: stick, left: [0.0, 0.0], ramp: 0.3}
  - {time: 3.4, do: stand}
  - {time: 3.8, do: play, clip: wave}

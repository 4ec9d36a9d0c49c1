# The paper's kind of show: stand, talk, walk a square, turn, stop, wave (about 47 s).
# Sides: 0.3 m/s forward (left stick y = 0.75) for ~3 s; corners: turn right in place at
# 0.8 rad/s for 90 deg (stick x = 1 held 1.56 s, plus the 0.4 s ramps: 0.8 x 1.96 = pi/2).
name: demo
duration: 47.5
background: [breathing, eye_idle, arm_idle, neck_idle]
script:
  - {time: 1.0, do: play, clip: hello}
  - {time: 2.0, do: stick, right: [-0.4, 0.2], ramp: 0.6}    # look left and up while talking
  - {time: 3.6, do: stick, right: [0.0, 0.0], ramp: 0.6}
  - {time: 4.5, do: walk}
  # side 1
  - {time: 5.0, do: stick, left: [0.0, 0.75], ramp: 0.5}
  - {time: 8.0, do: stick, left: [0.0, 0.0], ramp: 0.5}
  - {time: 8.6, do: stick, left: [1.0, 0.0], ramp: 0.4}
  - {time: 10.16, do: stick, left: [0.0, 0.0], ramp: 0.4}
  # side 2
  - {time: 11.0, do: stick, left: [0.0, 0.75], ramp: 0.5}
  - {time: 14.0, do: stick, left: [0.0, 0.0], ramp: 0.5}
  - {time: 14.6, do: stick, left: [1.0, 0.0], ramp: 0.4}
  - {time: 16.16, do: stick, left: [0.0, 0.0], ramp: 0.4}
  # side 3
  - {time: 17.0, do: stick, left: [0.0, 0.75], ramp: 0.5}
  - {time: 20.0, do: stick, left: [0.0, 0.0], ramp: 0.5}
  - {time: 20.6, do: stick, left: [1.0, 0.0], ramp: 0.4}
  - {time: 22.16, do: stick, left: [0.0, 0.0], ramp: 0.4}
  # side 4
  - {time: 23.0, do: stick, left: [0.0, 0.75], ramp: 0.5}
  - {time: 26.0, do: stick, left: [0.0, 0.0], ramp: 0.5}
  - {time: 26.6, do: stick, left: [1.0, 0.0], ramp: 0.4}
  - {time: 28.16, do: stick, left: [0.0, 0.0], ramp: 0.4}
  # turn to face back the other way (left, 180 deg: stick x = -1 for 3.53 s + ramps)
  - {time: 29.0, do: stick, left: [-1.0, 0.0], ramp: 0.4}
  - {time: 32.53, do: stick, left: [0.0, 0.0], ramp: 0.4}
  # stop: step in place for 2 s before standing. The standing policy starts its episodes at
  # rest, and switched to right after the turn (at 33.5 s) the shipped one fell 1.8 s later.
  - {time: 35.0, do: stand}
  - {time: 36.5, do: stick, right: [0.0, 0.3], ramp: 0.5}   # look up at the audience
  - {time: 37.0, do: play, clip: wave}
  - {time: 40.0, do: stick, right: [0.0, 0.0], ramp: 0.5}
  - {time: 41.0, do: play, clip: hello}

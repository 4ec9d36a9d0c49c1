# The paper's heel-toe ablation: walking on a flat-foot reference ("Tracking Performance": a
# policy trained without heel-toe walking looks more robotic). Without the heel-toe roll the
# turned right leg cannot reach the longest steps, so forward speed stops at 0.25 m/s (the
# reference library's IK fails above it); compare the two policies at or below that speed.
_include_: olaf_walk.yaml
reference:
  walk:
    heel_toe: false
    vx: [-0.2, -0.1, 0.0, 0.1, 0.25]
commands:
  ranges:
    vx: [-0.2, 0.25]

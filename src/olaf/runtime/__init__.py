"""Runtime: the layer that puppeteers Olaf as on the robot (paper, "Workflow", "Runtime").

- ``loop``: the sim-to-sim deployment loop in C MuJoCo (one world, CPU): exported policies at
  50 Hz, the training actuator pipeline at 600 Hz, the show functions' servo loops.
- ``animation``: the Animation Engine (background loops, triggered clips, joystick stage) and
  the clip file format; ``joystick``: the operator interface and scripted shows.
- ``switching``: standing <-> walking through the path frame without a jump in the targets.
- ``show``: the show functions' linkages, functional -> actuator maps, PD, jaw feedforward.
- ``policy``: loading exported policies (ONNX, TorchScript) and the PD-on-reference stand-in.
- ``observation``: the policy observation from C MuJoCo by the training code itself.

``python -m olaf.runtime [POLICY ...] [--show NAME] [--rerun OUT.rrd]`` runs a show.
"""

from olaf.runtime.animation import AnimationEngine, Clip, JoystickMapping, JoystickState
from olaf.runtime.joystick import IdleSource, ShowCommand, ShowScript
from olaf.runtime.policy import Policy, PolicyError, PolicyMetadata, ReferenceStandIn

__all__ = [
    "AnimationEngine",
    "Clip",
    "IdleSource",
    "JoystickMapping",
    "JoystickState",
    "Policy",
    "PolicyError",
    "PolicyMetadata",
    "ReferenceStandIn",
    "ShowCommand",
    "ShowScript",
]

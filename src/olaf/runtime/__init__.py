"""Runtime: the layer that puppeteers Olaf as on the robot (paper, "Workflow", "Runtime").

- ``loop``: the sim-to-sim deployment loop in C MuJoCo (one world, CPU): exported policies at
  50 Hz, the training actuator pipeline at 600 Hz, the show functions' servo loops.
- ``animation``: the Animation Engine (background loops, triggered clips, joystick stage) and
  the clip file format; ``joystick``: the operator interface and scripted shows.
- ``switching``: standing <-> walking through the path frame without a jump in the targets.
- ``show``: the show functions' servo loops (PD in actuator space, jaw feedforward); their
  ``linkages``, ``mechanisms`` (actuator state, Jacobian), ``show_maps`` (functional ->
  actuator fits), ``costume`` (its torque on the jaw, the feedforward), ``jaw_bench`` (the
  bench and the jaw study) and ``show_report`` (``python -m olaf.runtime.show_report``).
- ``policy``: loading exported policies (ONNX, TorchScript) and the PD-on-reference stand-in.
- ``observation``: the policy observation from C MuJoCo by the training code itself.

``python -m olaf.runtime [POLICY ...] [--show NAME] [--rerun OUT.rrd]`` runs a show.
"""

# Lazy: ``python -m olaf.runtime.show_report`` must not find its module imported by the package.
_EXPORTS = {
    "AnimationEngine": "animation",
    "Clip": "animation",
    "JoystickMapping": "animation",
    "JoystickState": "animation",
    "IdleSource": "joystick",
    "ShowCommand": "joystick",
    "ShowScript": "joystick",
    "Policy": "policy",
    "PolicyError": "policy",
    "PolicyMetadata": "policy",
    "ReferenceStandIn": "policy",
    "Runtime": "loop",
    "RuntimeOptions": "loop",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(f"olaf.runtime.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'olaf.runtime' has no attribute {name!r}")

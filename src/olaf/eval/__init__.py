"""The paper's experiments ("Results") in simulation: ``python -m olaf.eval <experiment>``.

- ``tracking``: joint-tracking error across the control-input range, falls, walking velocity,
  push survival (``olaf.eval.tracking``).
- ``thermal-fit``: least-squares fit of the thermal model from a torque/temperature log, with a
  demo on a richer simulated neck actuator (``olaf.eval.thermal_fit_experiment``; the log and its
  CSV in ``olaf.eval.thermal_log``, the model and its fit in ``olaf.eval.thermal_fit``, the demo's
  plant and head motions in ``olaf.eval.thermal_plant``).
- ``thermal-reward``: neck temperature with and without the thermal reward, and one hour of the
  look-up protocol (``olaf.eval.thermal_reward``).
- ``impact``: swing-phase foot velocity and height, touchdown speed, the footfall sound level
  in dB on the velocity model (``olaf.eval.impact``).
- ``heel-toe``: flat-foot against heel-toe reference: tracking and sole pitch
  (``olaf.eval.heel_toe``).
- ``thermal-tradeoff``: the neck's tracking-for-temperature trade the thermal reward's weights
  imply, without a policy (``olaf.eval.thermal_tradeoff``).

Metrics are small pure functions in ``olaf.eval.metrics``; loading a policy and the evaluation
setting of the environment are in ``olaf.eval.common``; the paper's numbers each experiment is set
beside are in ``olaf.eval.paper``. ``python -m olaf.eval`` (``olaf.eval.__main__``) lists the
experiments and runs one. See docs/results.md.
"""

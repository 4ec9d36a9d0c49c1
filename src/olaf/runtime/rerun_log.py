"""A runtime run as a rerun recording (rerun is imported only when one is written).

Entity paths, besides ``olaf.viz``'s robot (``world/robot/<body>``) and ground:

- ``world/path_frame``: the path frame p_PF (pose; an arrow along its heading);
- ``runtime/g/stand`` (7: neck pitch/yaw/roll, torso roll/pitch/yaw, height) and
  ``runtime/g/walk`` (6: neck pitch/yaw/roll, vx, vy, yaw rate): the control input of the
  active policy (gaps while the other one is active); ``runtime/mode`` (0 stand, 1 walk) and
  ``runtime/phase``;
- ``runtime/show/target``, ``runtime/show/measured`` (functional, rad, SHOW_JOINTS order),
  ``runtime/show/actuator_target`` (servo space), ``runtime/show/upper_jaw``;
- ``runtime/backbone/pd_target`` and ``runtime/backbone/q`` (15);
- ``runtime/temperature`` (deg C, the 15 backbone actuators), ``runtime/temperature/T_max``,
  ``runtime/temperature/neck``; ``runtime/foot_vz`` (m/s, left and right sole);
  ``runtime/tracking_error/joints`` (deg, per backbone joint against the reference) and
  ``runtime/tracking_error/mean``: play's series (``olaf.viz``), for one world;
- ``runtime/events``: text log of clip starts and ends, audio triggers, switches, falls.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from olaf.kinds import COMMAND_NAMES
from olaf.runtime.mechanisms import SHOW_JOINTS
from olaf.tasks import ThermalCfg
from olaf.viz import RerunLog

T_MAX = ThermalCfg.T_max


def _yaw_quat_xyzw(yaw: np.ndarray) -> np.ndarray:
    z = np.zeros_like(yaw)
    return np.stack((z, z, np.sin(yaw / 2), np.cos(yaw / 2)), axis=-1)


def write_rerun(runtime, path: str | Path | None = None, spawn: bool = False) -> str | None:
    """Send a finished run (``runtime.log``) to an .rrd file and/or a spawned viewer; returns why
    the viewer did not get it, if it did not (``RerunLog.viewer_problem``)."""
    import rerun as rr

    log = RerunLog(runtime.model, path=path, spawn=spawn, app_id="olaf_runtime")
    rec = log.rec
    log.log_robot_model("world/robot")
    A = runtime.log.arrays()
    n = len(A["time"])
    if n == 0:
        log.close()
        return log.viewer_problem
    steps, times = np.arange(n), A["time"]
    walking = np.array([m == "walk" for m in A["mode"]])
    g = A["command"]
    g_stand = np.where(walking[:, None], np.nan, g[:, :7])
    g_walk = np.where(walking[:, None], g[:, :6], np.nan)
    neck = [runtime.robot.groups["backbone"].index(j) for j in runtime.robot.groups["neck"]]
    error = np.degrees(np.abs(A["q"] - A["reference_q"]))  # deg, as play's tracking error
    scalars = {
        "runtime/g/stand": g_stand,
        "runtime/g/walk": g_walk,
        "runtime/mode": walking.astype(float),
        "runtime/phase": A["phase"],
        "runtime/show/target": A["show_targets"],
        "runtime/show/measured": A["show_q"],
        "runtime/show/actuator_target": A["show_actuator_targets"],
        "runtime/show/upper_jaw": A["upper_jaw"],
        "runtime/backbone/pd_target": A["pd_targets"],
        "runtime/backbone/q": A["q"],
        "runtime/temperature/neck": A["temperature"][:, neck],
        "runtime/temperature": A["temperature"],
        "runtime/temperature/T_max": np.full(n, T_MAX),
        "runtime/foot_vz": A["foot_vz"],
        "runtime/tracking_error/joints": error,
        "runtime/tracking_error/mean": error.mean(axis=1),
    }
    names = {
        "runtime/g/stand": COMMAND_NAMES["stand"],
        "runtime/g/walk": COMMAND_NAMES["walk"],
        "runtime/show/target": SHOW_JOINTS,
        "runtime/show/measured": SHOW_JOINTS,
        "runtime/show/actuator_target": SHOW_JOINTS,
        "runtime/backbone/pd_target": runtime.robot.groups["backbone"],
        "runtime/backbone/q": runtime.robot.groups["backbone"],
        "runtime/temperature/neck": runtime.robot.groups["neck"],
        "runtime/temperature": runtime.robot.groups["backbone"],
        "runtime/foot_vz": ["left", "right"],
        "runtime/tracking_error/joints": runtime.robot.groups["backbone"],
    }
    for p, k in names.items():
        log.series_names(p, k)
    log.send(steps, times, {"world/robot": (A["xpos"], A["xquat"])}, scalars)

    pf = A["path_frame"]
    index = [rr.TimeColumn("step", sequence=steps), rr.TimeColumn("sim_time", duration=times)]
    cols = rr.Transform3D.columns(
        translation=np.c_[pf[:, :2], np.zeros(n)], quaternion=_yaw_quat_xyzw(pf[:, 2])
    )
    rec.send_columns("world/path_frame", indexes=index, columns=cols)
    rec.log(
        "world/path_frame/heading",
        rr.Arrows3D(vectors=[[0.2, 0.0, 0.0]], colors=[[230, 60, 40, 255]]),
        static=True,
    )
    step_of = {round(float(t), 6): i for i, t in enumerate(times)}
    for e in runtime.log.events:
        rec.set_time("sim_time", duration=float(e.time))
        rec.set_time("step", sequence=int(step_of.get(round(float(e.time), 6), 0)))
        text = " ".join(x for x in (e.type, e.name, e.detail) if x)
        rec.log("runtime/events", rr.TextLog(text, level="INFO"))
    log.close()
    return log.viewer_problem

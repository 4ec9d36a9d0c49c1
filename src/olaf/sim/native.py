"""The actuator pipeline in MuJoCo's own actuator terms, for C MuJoCo (``sim.backend=mujoco``).

C MuJoCo is fast when it runs many substeps in one call (``mujoco.rollout``: C threads, no Python
between substeps), so the per-substep part of the pipeline (``olaf.actuators``) is expressed as
MuJoCo actuator dynamics that reproduce it step for step:

- first-order hold: the 12 substeps' controls are the ramp prev + (k + 1) / 12 (new - prev),
  laid out before the call (``hold_controls``);
- 37.5 Hz low-pass: ``dyntype=filterexact`` with tau = 1 / (2 pi fc), which updates
  act += (u - act) (1 - exp(-dt / tau)): the pipeline's ZOH-exact filter; ``actearly`` makes the
  force use the updated act, as the pipeline's PD uses the new filter output;
- PD: gain kp on act, affine bias -kp q - kd qd;
- torque limit: ``forcerange`` +-tau_max. The torque-speed derating is not a MuJoCo feature: the
  substeps run at +-tau_max, and a world whose applied torque left the derated band at some
  substep (``derating_violations``, through the pipeline's own ``torque_speed_limit``) is run
  again from that substep on, one substep at a time, with forcerange set to that band from the
  substep's joint speed, which is the pipeline's clip exactly (a clip to a sub-band of
  +-tau_max; the substeps before it were inside the band, so they stand);
- thermal model: integrated after the call from the recorded torques with the pipeline's own
  ``thermal_step`` (``thermal_substeps``), since temperature does not feed back into physics.

Integrator. The Warp backend's PD torque is explicit (a motor whose ctrl the pipeline computes)
under ``implicitfast``, which treats only velocity-dependent MuJoCo forces implicitly: joint
damping and the show servos' kv. Here the PD is a MuJoCo bias, which ``implicitfast`` would
integrate implicitly too; so this model uses ``Euler`` (implicit joint damping only, the PD
explicit) and moves the show servos' kv into their joints' damping, which Euler integrates
implicitly exactly as ``implicitfast`` does a position servo's kv. The two backends then
integrate the same equations.

Sensors appended after the MJCF's own (whose addresses do not move) record per substep what the
Warp backend's accumulators read: backbone torques and joint speeds, sole velocities, and foot,
foot-foot and body contacts.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import no_type_check

import mujoco
import numpy as np
import warp as wp

from olaf.actuators import (
    DECIMATION,
    LOWPASS_CUTOFF_HZ,
    PARAM_NAMES,
    pipeline_params,
    thermal_step,
    torque_speed_limit,
)
from olaf.robot import FEET, TERMINATION_BODIES

# Relative slack of the derating check: the float32 clip against MuJoCo's float64 torque.
_VIOLATION_RTOL = 1.0e-5


@dataclass(frozen=True)
class NativeLayout:
    """Where the native model keeps what the simulator reads (index arrays in backbone order)."""

    backbone_actuators: np.ndarray  # actuator ids
    backbone_act: np.ndarray  # act addresses: the low-pass filter state (empty: no filter)
    show_dofs: np.ndarray  # the show joints' dofs, whose damping carries the servos' kv
    show_kv: np.ndarray  # the show servos' kv, one per show dof
    torque: slice  # sensordata columns: applied backbone torque (15)
    joint_vel: slice  # backbone joint speeds (15) at the start of the substep
    foot_vel: slice  # sole velocities, world axes: left xyz, right xyz (6)
    foot_ground: slice  # contacts found: left foot / ground, right foot / ground (2)
    foot_foot: int  # left foot / right foot
    termination: slice  # each termination body / ground


def native_spec(
    robot,
    lowpass_cutoff_hz: float | None,
    gains: dict[str, np.ndarray],
    spec: mujoco.MjSpec | None = None,
) -> tuple[mujoco.MjSpec, dict]:
    """The robot's MJCF (params applied) with the backbone as MuJoCo PD actuators, the show servos'
    kv on their joints, the Euler integrator and the recording sensors. ``gains``: the pipeline's
    per-actuator kp, kd, tau_max (backbone order); ``spec``: the robot's spec to edit, in place
    and once (its recording sensors are added to it; default a fresh ``robot.spec()``; the
    runtime's has the show servos as motors, whose kv is zero). Returns the spec and the sensor
    names."""
    spec = robot.spec() if spec is None else spec
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    backbone = robot.groups["backbone"]
    for i, name in enumerate(backbone):
        a = spec.actuator(name)
        kp, kd, tau = (float(gains[k][i]) for k in ("kp", "kd", "tau_max"))
        if lowpass_cutoff_hz is None:
            a.dyntype = mujoco.mjtDyn.mjDYN_NONE
        else:
            a.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
            a.dynprm[0] = 1.0 / (2.0 * math.pi * lowpass_cutoff_hz)
            a.actearly = True
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.gainprm[0] = kp
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        a.biasprm[0:3] = [0.0, -kp, -kd]
        a.ctrllimited = False
        a.forcelimited = True
        a.forcerange = [-tau, tau]
    names: dict = {"torque": [], "joint_vel": [], "foot_vel": [], "foot_ground": [], "show_kv": []}
    for name in robot.groups["show"]:
        a = spec.actuator(name)
        kv = -float(a.biasprm[2])
        a.biasprm[2] = 0.0
        spec.joint(name).damping[0] += kv
        names["show_kv"].append(kv)

    serial = itertools.count()

    def add(kind: str, **kw) -> str:
        name = f"_olaf_{kind}_{next(serial)}"
        spec.add_sensor(name=name, **kw)
        return name

    S, O = mujoco.mjtSensor, mujoco.mjtObj
    for name in backbone:
        names["torque"].append(
            add("torque", type=S.mjSENS_ACTUATORFRC, objtype=O.mjOBJ_ACTUATOR, objname=name)
        )
    for name in backbone:
        names["joint_vel"].append(
            add("qd", type=S.mjSENS_JOINTVEL, objtype=O.mjOBJ_JOINT, objname=name)
        )
    for site in robot.foot_site_ids:
        names["foot_vel"].append(
            add(
                "foot_vel",
                type=S.mjSENS_FRAMELINVEL,
                objtype=O.mjOBJ_SITE,
                objname=robot.model.site(int(site)).name,
            )
        )

    def contact(kind: str, body1: str, body2: str) -> str:
        # data "found" (bit 0), no reduction, one slot: the number of contacts between the two
        return add(
            kind,
            type=S.mjSENS_CONTACT,
            objtype=O.mjOBJ_BODY,
            objname=body1,
            reftype=O.mjOBJ_BODY,
            refname=body2,
            intprm=[1, 0, 1],
        )

    for side in ("left", "right"):
        names["foot_ground"].append(contact("ground", FEET[side], "world"))
    names["foot_foot"] = contact("feet", FEET["left"], FEET["right"])
    names["termination"] = [contact("body", b, "world") for b in TERMINATION_BODIES]
    return spec, names


def native_model(
    robot,
    lowpass_cutoff_hz: float | None,
    gains: dict[str, np.ndarray],
    spec: mujoco.MjSpec | None = None,
) -> tuple[mujoco.MjModel, NativeLayout]:
    """Compile ``native_spec`` and find its addresses."""
    spec, names = native_spec(robot, lowpass_cutoff_hz, gains, spec)
    m = spec.compile()
    if m.nhfielddata:  # a terrain: the heights exactly as the robot's model has them
        m.hfield_data[:] = robot.model.hfield_data

    def columns(sensor_names: list[str]) -> slice:
        adr = [int(m.sensor(n).adr[0]) for n in sensor_names]
        dim = int(m.sensor(sensor_names[0]).dim[0])
        if adr != list(range(adr[0], adr[0] + dim * len(adr), dim)):
            raise RuntimeError(f"sensors {sensor_names} are not contiguous")
        return slice(adr[0], adr[0] + dim * len(adr))

    actuators = np.array([m.actuator(n).id for n in robot.groups["backbone"]], dtype=np.int64)
    show = robot.groups["show"]
    show_dofs = np.array([m.joint(n).dofadr[0] for n in show], dtype=np.int64)
    show_kv = np.array(names["show_kv"])
    act = m.actuator_actadr[actuators]
    layout = NativeLayout(
        backbone_actuators=actuators,
        backbone_act=act[act >= 0].astype(np.int64),
        show_dofs=show_dofs,
        show_kv=show_kv,
        torque=columns(names["torque"]),
        joint_vel=columns(names["joint_vel"]),
        foot_vel=columns(names["foot_vel"]),
        foot_ground=columns(names["foot_ground"]),
        foot_foot=int(m.sensor(names["foot_foot"]).adr[0]),
        termination=columns(names["termination"]),
    )
    return m, layout


def write_gains(model: mujoco.MjModel, layout: NativeLayout, kp, kd, tau_max) -> None:
    """One world's backbone PD gains and torque limits (arrays in backbone order)."""
    ids = layout.backbone_actuators
    model.actuator_gainprm[ids, 0] = kp
    model.actuator_biasprm[ids, 1] = -np.asarray(kp)
    model.actuator_biasprm[ids, 2] = -np.asarray(kd)
    write_forcerange(model, layout, -np.asarray(tau_max), tau_max)


def write_forcerange(model: mujoco.MjModel, layout: NativeLayout, lower, upper) -> None:
    """One world's backbone torque bounds (arrays in backbone order): +-tau_max, or the derated
    band where a substep is run again exactly."""
    ids = layout.backbone_actuators
    model.actuator_forcerange[ids, 0] = lower
    model.actuator_forcerange[ids, 1] = upper


def hold_controls(prev: np.ndarray, new: np.ndarray, decimation: int) -> np.ndarray:
    """(n, decimation, nact) first-order hold: substep k holds prev + (k + 1)/dec (new - prev)."""
    frac = (np.arange(1, decimation + 1, dtype=np.float64) / decimation)[None, :, None]
    return prev[:, None, :] + frac * (new - prev)[:, None, :]


# ---------------------------------------------------------------------------------------------
# What the recording sensors say about a policy step (``sensor``: (n, decimation, nsensordata)).


def substep_contacts(
    sensor: np.ndarray, layout: NativeLayout
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contacts found at any substep: foot / ground (n, 2), foot / foot (n,) and a termination
    body / ground (n,)."""
    return (
        np.any(sensor[:, :, layout.foot_ground] > 0, axis=1),
        np.any(sensor[:, :, layout.foot_foot] > 0, axis=1),
        np.any(sensor[:, :, layout.termination] > 0, axis=(1, 2)),
    )


def foot_dv_sums(
    sensor: np.ndarray, layout: NativeLayout, vz_end: np.ndarray, dv_max: float
) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2) per sole the sums over the substeps of dv_z^2 and of min(dv_z^2, dv_max^2)."""
    # sole vertical speeds v(t_0) .. v(t_11) from the sensors, v(t_12) from the new state
    vz = np.concatenate((sensor[:, :, layout.foot_vel][:, :, 2::3], vz_end[:, None, :]), axis=1)
    dv2 = np.diff(vz, axis=1) ** 2
    return dv2.sum(axis=1), np.minimum(dv2, dv_max**2).sum(axis=1)


# ---------------------------------------------------------------------------------------------
# The pipeline's own math on the recorded substeps (Warp's CPU device, one launch each).
#
# Kernels are Warp code, not Python: their parameters are annotated with Warp's array(dtype=...)
# calls, which are no static types, and Warp's stubs cannot type kernel bodies, so each
# @wp.kernel is also @no_type_check (which only sets an attribute Warp never reads) to keep mypy
# out of them.


@wp.kernel
@no_type_check
def derating_violations(
    torque: wp.array3d(dtype=float),  # (n, decimation, nact) applied at +-tau_max
    joint_vel: wp.array3d(dtype=float),  # (n, decimation, nact) at the start of each substep
    tau_max: wp.array2d(dtype=float),
    vel_derate: wp.array2d(dtype=float),
    vel_max: wp.array2d(dtype=float),
    first: wp.array(dtype=int),  # in/out (n,): decimation; out: the first substep out of band
):
    w, i = wp.tid()
    for k in range(torque.shape[1]):
        tau = torque[w, k, i]
        clipped = torque_speed_limit(
            tau, joint_vel[w, k, i], tau_max[w, i], vel_derate[w, i], vel_max[w, i]
        )
        if wp.abs(clipped - tau) > _VIOLATION_RTOL * tau_max[w, i]:
            wp.atomic_min(first, w, k)
            return


@wp.kernel
@no_type_check
def derated_band(
    joint_vel: wp.array2d(dtype=float),  # (n, nact)
    tau_max: wp.array2d(dtype=float),
    vel_derate: wp.array2d(dtype=float),
    vel_max: wp.array2d(dtype=float),
    lower: wp.array2d(dtype=float),  # out: the pipeline's clip bounds at these speeds
    upper: wp.array2d(dtype=float),
):
    w, i = wp.tid()
    big = 2.0 * tau_max[w, i] + 1.0
    v = joint_vel[w, i]
    lower[w, i] = torque_speed_limit(-big, v, tau_max[w, i], vel_derate[w, i], vel_max[w, i])
    upper[w, i] = torque_speed_limit(big, v, tau_max[w, i], vel_derate[w, i], vel_max[w, i])


@wp.kernel
@no_type_check
def thermal_substeps(
    dt: float,
    torque: wp.array3d(dtype=float),  # (n, decimation, nact) applied torques
    alpha: wp.array2d(dtype=float),
    beta: wp.array2d(dtype=float),
    t_ambient: wp.array2d(dtype=float),
    temperature: wp.array2d(dtype=float),  # in/out (n, nact)
    last_torque: wp.array2d(dtype=float),  # out: the last substep's torque
    torque_sq_mean: wp.array2d(dtype=float),  # out: mean over the substeps of tau^2
    temperature_rate: wp.array2d(dtype=float),  # out: (T_end - T_start) / policy dt
):
    w, i = wp.tid()
    n = torque.shape[1]
    t_start = temperature[w, i]
    t = t_start
    sq = float(0.0)  # noqa: UP018 (warp: a mutable local needs its type constructor)
    tau = float(0.0)  # noqa: UP018
    for k in range(n):
        tau = torque[w, k, i]
        sq = sq + tau * tau / float(n)
        t = thermal_step(t, tau, alpha[w, i], beta[w, i], t_ambient[w, i], dt)
    temperature[w, i] = t
    last_torque[w, i] = tau
    torque_sq_mean[w, i] = sq
    temperature_rate[w, i] = (t - t_start) / (dt * float(n))


def launch_derated_band(joint_vel, params: dict, lower, upper) -> None:
    """``derated_band`` for these worlds' joint speeds (n, nact) into ``lower``/``upper``;
    ``params``: tau_max, vel_derate, vel_max arrays of the same worlds."""
    wp.launch(
        derated_band,
        dim=joint_vel.shape,
        inputs=[joint_vel, params["tau_max"], params["vel_derate"], params["vel_max"]],
        outputs=[lower, upper],
        device="cpu",
    )


def launch_thermal(
    dt: float, torque, params: dict, temperature, last_torque, torque_sq_mean, temperature_rate
) -> None:
    """``thermal_substeps`` over the recorded torques (n, decimation, nact), with the thermal
    parameters of ``params``."""
    wp.launch(
        thermal_substeps,
        dim=temperature.shape,
        inputs=[
            dt,
            torque,
            params["thermal_alpha"],
            params["thermal_beta"],
            params["thermal_T_ambient"],
        ],
        outputs=[temperature, last_torque, torque_sq_mean, temperature_rate],
        device="cpu",
    )


# ---------------------------------------------------------------------------------------------
# One world stepped from Python.


class NativeActuators:
    """The C backend's actuator pipeline for one ``mujoco.MjData`` stepped from Python: the
    runtime, whose show-function servo loops run between the substeps.

    The model is ``native_model``'s (``self.model``; build the ``MjData`` from it) and the math is
    ``MujocoSimulator``'s: the hold as the backbone's controls, low-pass and PD inside MuJoCo, the
    thermal model from the applied torques (``thermal_substeps``). The derating is applied as that
    simulator's exact re-run applies it: before a substep whose joint speeds reach a derated
    band, ``forcerange`` is set to the band (``derated_band``); here no re-run is needed, since
    each substep's speeds are known before it runs. Nominal parameters (the runtime does not
    randomize).

    Per policy step: ``set_targets``, then per substep ``before_substep``, ``mj_step``,
    ``after_substep``, then ``finish`` (``step`` does it all when nothing runs in between).
    ``temperature``, ``torque``, ``torque_sq_mean``, ``temperature_rate`` and ``params`` are
    (1, nact) torch views, as the simulators' are.
    """

    def __init__(
        self,
        robot,
        spec: mujoco.MjSpec | None = None,
        decimation: int = DECIMATION,
        lowpass_cutoff_hz: float | None = LOWPASS_CUTOFF_HZ,
    ):
        params = pipeline_params(robot)
        self.model, self.layout = native_model(robot, lowpass_cutoff_hz, params, spec)
        self.decimation = int(decimation)
        self.physics_dt = float(self.model.opt.timestep)
        self._bb = self.layout.backbone_actuators
        self._dof = robot.dof_ids("backbone")
        self._qpos = robot.qpos_ids("backbone")
        na = len(self._bb)

        def row(values=None):
            if values is None:
                return wp.zeros((1, na), dtype=float, device="cpu")
            return wp.array(np.asarray(values, np.float32)[None], dtype=float, device="cpu")

        self._param = {k: row(params[k]) for k in PARAM_NAMES}
        self._tau_max = np.asarray(params["tau_max"], np.float64)
        self._vel_derate = np.asarray(params["vel_derate"], np.float64)
        self._temperature, self._torque = row(), row()
        self._torque_sq_mean, self._temperature_rate = row(), row()
        self._qd, self._lower, self._upper = row(), row(), row()
        self._rec_torque = wp.zeros((1, self.decimation, na), dtype=float, device="cpu")
        # numpy views of the host arrays, made once (the 600 Hz path)
        self._np = {k: getattr(self, f"_{k}").numpy() for k in ("qd", "lower", "upper")}
        self._np["rec_torque"] = self._rec_torque.numpy()
        t = wp.to_torch
        self.params = {k: t(v) for k, v in self._param.items()}
        self.temperature, self.torque = t(self._temperature), t(self._torque)
        self.torque_sq_mean = t(self._torque_sq_mean)
        self.temperature_rate = t(self._temperature_rate)
        self.target_new = np.zeros(na)
        self._controls = np.zeros((self.decimation, na))
        self._banded = False

    def reset(
        self,
        data: mujoco.MjData,
        target: np.ndarray | None = None,
        temperature: np.ndarray | None = None,
    ) -> None:
        """Hold ``target`` (default: the current joint positions), the filter settled on it;
        temperature defaults to ambient."""
        target = data.qpos[self._qpos] if target is None else target
        self.target_new = np.asarray(target, dtype=np.float64).copy()
        self._controls[:] = self.target_new
        if len(self.layout.backbone_act):  # the low-pass filter's state
            data.act[self.layout.backbone_act] = self.target_new
        ambient = self._param["thermal_T_ambient"].numpy()[0]
        self._temperature.numpy()[0] = ambient if temperature is None else temperature
        for a in (self._torque, self._torque_sq_mean, self._temperature_rate):
            a.zero_()
        write_forcerange(self.model, self.layout, -self._tau_max, self._tau_max)
        self._banded = False

    def set_targets(self, target: np.ndarray) -> None:
        """The PD targets of the next policy step; the hold ramps to them over its substeps."""
        prev, self.target_new = self.target_new, np.asarray(target, dtype=np.float64).copy()
        self._controls = hold_controls(prev[None], self.target_new[None], self.decimation)[0]

    def before_substep(self, k: int, data: mujoco.MjData) -> None:
        """Substep k's control, and its torque band where the joint speeds derate it."""
        data.ctrl[self._bb] = self._controls[k]
        qd = data.qvel[self._dof]
        derated = bool(np.any(np.abs(qd) > self._vel_derate))
        if derated or self._banded:  # a band to set, or one to lift
            self._np["qd"][0] = qd
            launch_derated_band(self._qd, self._param, self._lower, self._upper)
            write_forcerange(self.model, self.layout, self._np["lower"][0], self._np["upper"][0])
            self._banded = derated

    def after_substep(self, k: int, data: mujoco.MjData) -> None:
        """Record substep k's applied backbone torques (after its ``mj_step``)."""
        self._np["rec_torque"][0, k] = data.actuator_force[self._bb]

    def finish(self) -> None:
        """The thermal model over the policy step's recorded torques."""
        launch_thermal(
            self.physics_dt,
            self._rec_torque,
            self._param,
            self._temperature,
            self._torque,
            self._torque_sq_mean,
            self._temperature_rate,
        )

    def step(self, data: mujoco.MjData, target: np.ndarray | None = None) -> None:
        """One policy step with nothing between the substeps."""
        if target is not None:
            self.set_targets(target)
        for k in range(self.decimation):
            self.before_substep(k, data)
            mujoco.mj_step(self.model, data)
            self.after_substep(k, data)
        self.finish()

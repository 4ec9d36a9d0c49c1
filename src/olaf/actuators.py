"""Olaf's actuator pipeline: first-order hold, 37.5 Hz low-pass, PD, torque limits, thermal model.

One policy step (50 Hz) becomes ``decimation`` = 12 physics substeps (600 Hz). For every backbone
actuator (legs + neck, 15) and substep k = 0..11:

1. First-order hold (paper, "Implementation"): the PD target moves linearly from the previous
   policy target to the new one, u_k = prev + (k + 1) / 12 (new - prev), so the last substep
   reaches the new target and a held target stays exactly constant.
2. Low-pass, first order, cut-off fc = 37.5 Hz, discretised exactly for a zero-order-held input
   (ZOH): y_k = y_{k-1} + alpha (u_k - y_{k-1}), alpha = 1 - exp(-2 pi fc dt). Unit DC gain. The
   discrete filter's gain at fc is 0.7117 (-2.95 dB), not exactly 1/sqrt(2): ZOH matches the
   continuous filter's step response, not its frequency response; the -3 dB point falls at
   37.9 Hz (``lowpass_gain`` gives the exact response).
3. PD: tau = kp (y - q) - kd qd (target velocity zero, as in BDX).
4. Torque limits: |tau| <= tau_max, and in the motoring direction (tau and qd of the same sign)
   the limit falls linearly from tau_max at |qd| = vel_derate to zero at vel_max (BDX's actuator
   model); braking torque keeps tau_max. This clipped torque is written to MuJoCo's ``ctrl``
   (``<motor>`` actuators, ctrl = joint torque) and is what the thermal model and the torque
   rewards see. Joint friction (static and viscous) and reflected inertia are in the MJCF
   (frictionloss, damping, armature, applied from params.yaml by ``olaf.robot``), not here.
5. Thermal model (paper eq. temp_model): dT/dt = -alpha (T - T_ambient) + beta tau^2, stepped
   exactly for tau constant over the substep: T' = T + phi(alpha dt) dt dT/dt, with
   phi(x) = (1 - exp(-x)) / x (series for small x, so float32 keeps the slow time constants).

The math lives once, in the ``@wp.func`` functions below, called by one fused kernel per substep
(``actuator_substep``). The batched simulator launches that kernel inside its (captured) substep
loop. C MuJoCo (``sim.backend=mujoco`` and the runtime) expresses the same steps as MuJoCo's own
actuator dynamics and reuses these functions for the derating and the thermal model
(``olaf.sim.native``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import no_type_check

import numpy as np
import torch
import warp as wp

import olaf.warp_log  # noqa: F401  (Warp quiet before any kernel module loads)
from olaf import worlds as W

DECIMATION = 12  # physics substeps per policy step: 600 Hz / 50 Hz
LOWPASS_CUTOFF_HZ = 37.5

# Per-world actuator parameters (keys of ``Robot.actuator_params``) the pipeline uses.
PARAM_NAMES = (
    "kp",
    "kd",
    "tau_max",
    "vel_derate",
    "vel_max",
    "thermal_alpha",
    "thermal_beta",
    "thermal_T_ambient",
)
# Stands in for "no torque-speed curve" (vel_max = inf in params), finite for clean float32 math.
_NO_DERATE_SPEED = 1.0e9


# ---------------------------------------------------------------------------------------------
# The per-substep math, once.


@wp.func
def first_order_hold(prev: float, new: float, substep: int, decimation: int) -> float:
    """Target at substep k of a policy step: linear from prev, reaching new at the last substep."""
    return prev + float(substep + 1) / float(decimation) * (new - prev)


@wp.func
def low_pass(state: float, u: float, alpha: float) -> float:
    """First-order IIR low-pass step, y' = y + alpha (u - y)."""
    return state + alpha * (u - state)


@wp.func
def pd_torque(q_target: float, q: float, qd: float, kp: float, kd: float) -> float:
    """PD torque toward a position target with zero target velocity."""
    return kp * (q_target - q) - kd * qd


@wp.func
def torque_speed_limit(
    tau: float, qd: float, tau_max: float, vel_derate: float, vel_max: float
) -> float:
    """Clip tau to +-tau_max, derated linearly to zero between vel_derate and vel_max when motoring.

    The positive bound falls as qd rises above vel_derate, the negative bound as qd falls below
    -vel_derate; a torque opposing the motion (braking) keeps the full tau_max.
    """
    span = wp.max(vel_max - vel_derate, 1.0e-6)
    upper = tau_max * wp.clamp((vel_max - qd) / span, 0.0, 1.0)
    lower = -tau_max * wp.clamp((vel_max + qd) / span, 0.0, 1.0)
    return wp.clamp(tau, lower, upper)


@wp.func
def thermal_rate(
    temperature: float, tau: float, alpha: float, beta: float, t_ambient: float
) -> float:
    """dT/dt = -alpha (T - T_ambient) + beta tau^2 (Joule heating ~ tau^2)."""
    return -alpha * (temperature - t_ambient) + beta * tau * tau


@wp.func
def thermal_step(
    temperature: float, tau: float, alpha: float, beta: float, t_ambient: float, dt: float
) -> float:
    """Exact step of the thermal model over dt for constant tau.

    T(t + dt) = T + phi(alpha dt) dt dT/dt with phi(x) = (1 - exp(-x)) / x; phi -> 1 as alpha -> 0
    (pure heating). The series keeps float32 accurate for alpha dt ~ 1e-5 (neck: 6e-5).
    """
    x = alpha * dt
    phi = float(1.0)  # noqa: UP018 (warp: a mutable local needs its type constructor)
    if x < 1.0e-3:
        phi = 1.0 - 0.5 * x + x * x / 6.0
    else:
        phi = (1.0 - wp.exp(-x)) / x
    return temperature + phi * dt * thermal_rate(temperature, tau, alpha, beta, t_ambient)


# A kernel is Warp code, not Python: its parameters are annotated with Warp's array(dtype=...)
# calls, which are no static types, and Warp's stubs cannot type kernel bodies, so it is also
# @no_type_check (which only sets an attribute Warp never reads) to keep mypy out of it.
@wp.kernel
@no_type_check
def actuator_substep(
    # Which substep of the policy step, and constants.
    substep: int,
    decimation: int,
    lowpass_alpha: float,
    dt: float,
    # Where actuator i reads and writes: qpos address, dof address, ctrl (actuator) index.
    qpos_adr: wp.array(dtype=int),
    dof_adr: wp.array(dtype=int),
    ctrl_adr: wp.array(dtype=int),
    # Physics state (nworld, nq) / (nworld, nv).
    qpos: wp.array2d(dtype=float),
    qvel: wp.array2d(dtype=float),
    # Policy targets (nworld, nact): previous and new.
    target_prev: wp.array2d(dtype=float),
    target_new: wp.array2d(dtype=float),
    # Per-world actuator parameters (nworld, nact).
    kp: wp.array2d(dtype=float),
    kd: wp.array2d(dtype=float),
    tau_max: wp.array2d(dtype=float),
    vel_derate: wp.array2d(dtype=float),
    vel_max: wp.array2d(dtype=float),
    thermal_alpha: wp.array2d(dtype=float),
    thermal_beta: wp.array2d(dtype=float),
    thermal_t_ambient: wp.array2d(dtype=float),
    # State carried across substeps (nworld, nact).
    filtered_target: wp.array2d(dtype=float),
    temperature: wp.array2d(dtype=float),
    temperature_start: wp.array2d(dtype=float),
    # Outputs: the applied torque, its per-policy-step mean square, the mean dT/dt of the step.
    torque: wp.array2d(dtype=float),
    torque_sq_mean: wp.array2d(dtype=float),
    temperature_rate: wp.array2d(dtype=float),
    ctrl: wp.array2d(dtype=float),
):
    w, i = wp.tid()
    q = qpos[w, qpos_adr[i]]
    qd = qvel[w, dof_adr[i]]

    u = first_order_hold(target_prev[w, i], target_new[w, i], substep, decimation)
    y = low_pass(filtered_target[w, i], u, lowpass_alpha)
    filtered_target[w, i] = y

    tau = pd_torque(y, q, qd, kp[w, i], kd[w, i])
    tau = torque_speed_limit(tau, qd, tau_max[w, i], vel_derate[w, i], vel_max[w, i])
    ctrl[w, ctrl_adr[i]] = tau
    torque[w, i] = tau

    t_now = temperature[w, i]
    if substep == 0:
        temperature_start[w, i] = t_now
        torque_sq_mean[w, i] = tau * tau / float(decimation)
    else:
        torque_sq_mean[w, i] = torque_sq_mean[w, i] + tau * tau / float(decimation)
    t_next = thermal_step(
        t_now, tau, thermal_alpha[w, i], thermal_beta[w, i], thermal_t_ambient[w, i], dt
    )
    temperature[w, i] = t_next

    if substep == decimation - 1:
        temperature_rate[w, i] = (t_next - temperature_start[w, i]) / (dt * float(decimation))
        # The next policy step holds from here unless a new target arrives.
        target_prev[w, i] = target_new[w, i]


# ---------------------------------------------------------------------------------------------
# Host-side helpers.


def lowpass_alpha(cutoff_hz: float | None, dt: float) -> float:
    """ZOH-exact coefficient of the first-order low-pass; None (no filter) gives 1."""
    if cutoff_hz is None:
        return 1.0
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)


def lowpass_gain(freq_hz: float, cutoff_hz: float, dt: float) -> float:
    """Exact magnitude response |H(e^{j w dt})| of the discrete filter at freq_hz."""
    a = lowpass_alpha(cutoff_hz, dt)
    z1 = np.exp(-1j * 2.0 * np.pi * freq_hz * dt)
    return float(abs(a / (1.0 - (1.0 - a) * z1)))


def action_to_target(
    action: torch.Tensor, q_default: torch.Tensor, action_scale: torch.Tensor
) -> torch.Tensor:
    """Policy action -> joint position targets: offsets scaled around the default pose."""
    return q_default + action_scale * action


def pipeline_params(robot, group: str = "backbone") -> dict[str, np.ndarray]:
    """The pipeline's per-actuator parameters from the robot (vel_max = inf -> no derate)."""
    p = robot.actuator_params(group)
    out = {k: np.asarray(p[k], dtype=np.float64).copy() for k in PARAM_NAMES}
    no_curve = ~np.isfinite(out["vel_max"]) | ~np.isfinite(out["vel_derate"])
    out["vel_derate"][no_curve] = _NO_DERATE_SPEED
    out["vel_max"][no_curve] = _NO_DERATE_SPEED
    return out


@dataclass
class ActuatorIndex:
    """Where the pipeline's actuators live in qpos, qvel and ctrl."""

    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    ctrl_adr: np.ndarray

    @classmethod
    def from_robot(cls, robot, group: str = "backbone") -> ActuatorIndex:
        return cls(robot.qpos_ids(group), robot.dof_ids(group), robot.actuator_ids(group))


class ActuatorPipeline:
    """State and per-world parameters of the pipeline's actuators on one Warp device.

    Every array is allocated once and exposed to torch as a zero-copy view (``.targets``,
    ``.params`` ...), so a CUDA graph that captured ``launch`` stays valid: write into the views,
    never replace them.
    """

    def __init__(
        self,
        params: dict[str, np.ndarray],
        index: ActuatorIndex,
        num_worlds: int,
        physics_dt: float,
        device: str | wp.Device = "cpu",
        decimation: int = DECIMATION,
        lowpass_cutoff_hz: float | None = LOWPASS_CUTOFF_HZ,
    ):
        self.device = wp.get_device(device)
        self.num_worlds = int(num_worlds)
        self.num_actuators = len(index.qpos_adr)
        self.decimation = int(decimation)
        self.physics_dt = float(physics_dt)
        self.lowpass_cutoff_hz = lowpass_cutoff_hz
        self.lowpass_alpha = lowpass_alpha(lowpass_cutoff_hz, physics_dt)
        shape = (self.num_worlds, self.num_actuators)

        def zeros():
            return wp.zeros(shape, dtype=float, device=self.device)

        def index_array(a):
            return wp.array(np.asarray(a, dtype=np.int32), dtype=int, device=self.device)

        self._qpos_adr = index_array(index.qpos_adr)
        self._dof_adr = index_array(index.dof_adr)
        self._ctrl_adr = index_array(index.ctrl_adr)
        self.index = index

        self._param = {}
        self.param_defaults: dict[str, np.ndarray] = {}
        for name in PARAM_NAMES:
            values = np.asarray(params[name], dtype=np.float32)
            if values.shape != (self.num_actuators,):
                raise ValueError(
                    f"actuator parameter {name!r}: shape {values.shape}, not {shape[1:]}"
                )
            self.param_defaults[name] = values.copy()
            self._param[name] = wp.array(
                np.tile(values, (self.num_worlds, 1)), dtype=float, device=self.device
            )

        self._target_prev = zeros()
        self._target_new = zeros()
        self._filtered = zeros()
        self._temperature = zeros()
        self.temperature_start = zeros()
        self._torque = zeros()
        self._torque_sq_mean = zeros()
        self._temperature_rate = zeros()

        # Zero-copy torch views, created once.
        t = wp.to_torch
        self.params: dict[str, torch.Tensor] = {k: t(v) for k, v in self._param.items()}
        self.target_prev = t(self._target_prev)
        self.targets = t(self._target_new)  # write the new policy targets here
        self.filtered_target = t(self._filtered)
        self.temperature = t(self._temperature)
        self.torque = t(self._torque)  # applied torque of the last substep
        self.torque_sq_mean = t(self._torque_sq_mean)  # mean over the substeps of tau^2
        self.temperature_rate = t(self._temperature_rate)  # mean dT/dt over the policy step

    def launch(self, substep: int, qpos: wp.array, qvel: wp.array, ctrl: wp.array) -> None:
        """One substep for all worlds: read q, qd; write ctrl = applied torque; step T."""
        p = self._param
        wp.launch(
            actuator_substep,
            dim=(self.num_worlds, self.num_actuators),
            inputs=[
                int(substep),
                self.decimation,
                float(self.lowpass_alpha),
                self.physics_dt,
                self._qpos_adr,
                self._dof_adr,
                self._ctrl_adr,
                qpos,
                qvel,
                self._target_prev,
                self._target_new,
                p["kp"],
                p["kd"],
                p["tau_max"],
                p["vel_derate"],
                p["vel_max"],
                p["thermal_alpha"],
                p["thermal_beta"],
                p["thermal_T_ambient"],
                self._filtered,
                self._temperature,
                self.temperature_start,
                self._torque,
                self._torque_sq_mean,
                self._temperature_rate,
                ctrl,
            ],
            device=self.device,
        )

    def reset(
        self, world_ids: torch.Tensor, target: torch.Tensor, temperature: torch.Tensor | None = None
    ) -> None:
        """Hold ``target`` (n, nact) from now on in these worlds; temperature default: ambient.

        ``world_ids``: indices, or a bool mask with values for every world (``olaf.worlds``)."""
        for view in (self.target_prev, self.targets, self.filtered_target):
            W.assign(view, world_ids, target)
        if temperature is None:
            temperature = W.take(self.params["thermal_T_ambient"], world_ids)
        W.assign(self.temperature, world_ids, temperature)
        for view in (self.torque, self.torque_sq_mean, self.temperature_rate):
            W.assign(view, world_ids, 0.0)

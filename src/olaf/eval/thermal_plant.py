"""The thermal-fit demo's data (paper "Thermal Model Evaluation", in simulation): a neck actuator
whose thermal plant is richer than the fitted model (``TwoNodePlant``: winding and housing nodes,
copper resistance rising with temperature, torque ripple, sensor noise, 1 degC quantisation as the
actuator reports), driven by the neck-pitch torque of scripted head motions
(``head_motion_program``, MuJoCo inverse dynamics in ``neck_torque_inverse_dynamics``);
``demo_logs`` cuts its log into the fit and the unseen validation part.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from olaf.eval.thermal_fit import linear_recursion
from olaf.eval.thermal_log import DT, ThermalLog
from olaf.robot import load_robot


@dataclass
class TwoNodePlant:
    """A neck actuator's thermal plant with more physics than the fitted model.

    Winding (what the sensor reads) and housing nodes; the housing exchanges heat with the
    costume's inside air. Joule heating beta_w tau^2 grows with the copper's resistance,
    (1 + 0.00393 (T_w - 25)). Numbers: a GO-M8010-class motor in a costumed neck, chosen so the
    winding heats about like the paper's fit (a few tens of seconds to the housing) while the
    housing adds a ten-minute mode the first-order model cannot represent.
    """

    beta_w: float = 0.30  # degC/(s (N m)^2) at 25 degC: winding heating per tau^2
    copper_coeff: float = 0.00393  # 1/degC: copper resistance temperature coefficient
    k_wh: float = 0.040  # 1/s: winding -> housing (winding time constant 25 s)
    k_hw: float = 0.0020  # 1/s: housing <- winding (housing 20x the winding's heat capacity)
    k_ha: float = 0.0050  # 1/s: housing -> air inside the costume (200 s)
    T_air: float = 38.0  # degC: air inside the costume
    ripple_Nm: float = 0.25  # std of the torque ripple from balance and PD corrections
    ripple_hz: float = 8.0  # its bandwidth
    torque_noise_Nm: float = 0.05  # current-sensing noise on the logged torque
    sensor_noise_C: float = 0.3  # temperature sensor noise before quantisation
    quantum_C: float = 1.0  # the actuator reports whole degrees

    def discretize(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, Gamma): x' = A x + b stepped exactly over dt, b constant: x+ = Phi x + Gamma b."""
        A = np.array([[-self.k_wh, self.k_wh], [self.k_hw, -(self.k_hw + self.k_ha)]])
        w, V = np.linalg.eig(A)  # real, negative: a passive thermal network
        Phi = (V @ np.diag(np.exp(w * dt)) @ np.linalg.inv(V)).real
        Gamma = np.linalg.solve(A, Phi - np.eye(2))
        return Phi, Gamma

    def simulate(
        self,
        torque: np.ndarray,
        T0: float,
        rng: np.random.Generator,
        dt: float = DT,
        substeps: int = 12,
    ) -> dict[str, np.ndarray]:
        """Drive the plant with a 50 Hz torque command (held linear between samples, plus
        ripple at 600 Hz); return what the robot would log and the true winding temperature."""
        n = len(torque)
        h = dt / substeps
        # Ripple: white noise through a first-order low-pass at ripple_hz, scaled to ripple_Nm.
        a = math.exp(-2 * math.pi * self.ripple_hz * h)
        white = rng.standard_normal(n * substeps) * self.ripple_Nm * math.sqrt(1 - a * a)
        ripple = linear_recursion(a, white[:-1], white[0])
        s = np.arange(substeps) / substeps
        nxt = np.append(torque[1:], torque[-1])
        tau_fine = torque[:, None] + (nxt - torque)[:, None] * s[None, :]
        tau_fine = tau_fine + ripple.reshape(n, substeps)
        heating_sq = np.mean(tau_fine**2, axis=1)  # mean tau^2 over each 50 Hz interval
        Phi, Gamma = self.discretize(dt)
        p00, p01, p10, p11 = Phi.ravel()
        g00, g01, g10, g11 = Gamma.ravel()
        air_in = self.k_ha * self.T_air
        Tw, Th = np.empty(n), np.empty(n)
        w, hh = float(T0), float(T0)
        for k in range(n):  # a recursion in time (the copper term makes it nonlinear)
            Tw[k], Th[k] = w, hh
            bw = self.beta_w * (1.0 + self.copper_coeff * (w - 25.0)) * heating_sq[k]
            w, hh = (
                p00 * w + p01 * hh + g00 * bw + g01 * air_in,
                p10 * w + p11 * hh + g10 * bw + g11 * air_in,
            )
        reading = Tw + self.sensor_noise_C * rng.standard_normal(n)
        measured = np.round(reading / self.quantum_C) * self.quantum_C
        logged_torque = tau_fine[:, 0] + self.torque_noise_Nm * rng.standard_normal(n)
        return {
            "winding_C": Tw,
            "housing_C": Th,
            "measured_C": measured,
            "torque_Nm": logged_torque,
            "heating_tau_sq": heating_sq,
        }


def min_jerk(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-jerk blend 10 s^3 - 15 s^4 + 6 s^5 and its first two derivatives in s."""
    return (
        s**3 * (10 - 15 * s + 6 * s**2),
        30 * s**2 * (1 - s) ** 2,
        60 * s * (1 - s) * (1 - 2 * s),
    )


def head_motion_program(seconds: float, rng: np.random.Generator, dt: float = DT, ranges=None):
    """Scripted gaze of a character on stage: hold a gaze for 1-10 s, move to the next in
    0.4-1.5 s (minimum jerk), with a slow idle sway on top. Olaf is short, so he often looks up
    at the people around him (35 % of gazes at pitch -0.7..-0.3 rad), else ahead (45 %) or down
    (20 %); yaw over the standing command range, small roll tilts.

    Returns neck (pitch, yaw, roll) positions, velocities and accelerations, (n, 3) each.
    """
    ranges = ranges or {
        "neck_pitch": (-0.7, 0.4),
        "neck_yaw": (-1.0, 1.0),
        "neck_roll": (-0.3, 0.3),
    }
    n = int(round(seconds / dt))
    t = np.arange(n) * dt
    q, qd, qdd = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    p_lo, p_hi = ranges["neck_pitch"]
    y_lo, y_hi = ranges["neck_yaw"]
    r_lo, r_hi = ranges["neck_roll"]

    def gaze():
        mode = rng.choice(3, p=(0.35, 0.45, 0.20))
        pitch = (
            rng.uniform(p_lo, -0.3)
            if mode == 0
            else rng.uniform(-0.2, 0.2)
            if mode == 1
            else rng.uniform(0.2, p_hi)
        )
        return np.array([pitch, rng.uniform(y_lo, y_hi), 0.3 * rng.uniform(r_lo, r_hi)])

    start, here = 0.0, np.zeros(3)
    while start < t[-1] + dt:
        move, hold = rng.uniform(0.4, 1.5), rng.uniform(1.0, 10.0)
        target = gaze()
        sel = (t >= start) & (t < start + move)
        s = (t[sel] - start) / move
        b, bd, bdd = min_jerk(s)
        q[sel] = here + np.outer(b, target - here)
        qd[sel] = np.outer(bd / move, target - here)
        qdd[sel] = np.outer(bdd / move**2, target - here)
        q[(t >= start + move) & (t < start + move + hold)] = target
        here, start = target, start + move + hold
    # Idle sway: a breathing-like nod and a slow drift (0.25 Hz, 0.07 Hz).
    w1, w2 = 2 * np.pi * 0.25, 2 * np.pi * 0.07
    sway = np.stack((0.03 * np.sin(w1 * t), 0.05 * np.sin(w2 * t), 0.02 * np.sin(w1 * t + 1)), 1)
    q += sway
    qd += np.stack(
        (0.03 * w1 * np.cos(w1 * t), 0.05 * w2 * np.cos(w2 * t), 0.02 * w1 * np.cos(w1 * t + 1)), 1
    )
    qdd += np.stack(
        (
            -0.03 * w1**2 * np.sin(w1 * t),
            -0.05 * w2**2 * np.sin(w2 * t),
            -0.02 * w1**2 * np.sin(w1 * t + 1),
        ),
        1,
    )
    return t, q, qd, qdd


def neck_torque_inverse_dynamics(robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray):
    """Neck joint torques (n, 3) that move the head along (q, qd, qdd) with the robot standing
    in its ``stand`` keyframe (MuJoCo inverse dynamics: gravity, inertia incl. the reflected
    armature, Coriolis), plus the joint's viscous damping and Coulomb friction (params.yaml)."""
    model = robot.model
    data = mujoco.MjData(model)
    qpos0 = robot.keyframe_qpos("stand")
    qadr, dadr = robot.qpos_ids("neck"), robot.dof_ids("neck")
    damping = model.dof_damping[dadr]
    friction = model.dof_frictionloss[dadr]
    saved = model.opt.disableflags
    model.opt.disableflags = saved | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    tau = np.empty_like(q)
    try:
        for k in range(len(q)):  # a loop over time samples of one robot
            data.qpos[:] = qpos0
            data.qpos[qadr] = q[k]
            data.qvel[:] = 0.0
            data.qvel[dadr] = qd[k]
            data.qacc[:] = 0.0
            data.qacc[dadr] = qdd[k]
            mujoco.mj_inverse(model, data)
            tau[k] = data.qfrc_inverse[dadr]
    finally:
        model.opt.disableflags = saved
    # qfrc_inverse already nets out the passive damping force; the motor supplies it.
    return tau + damping * qd + friction * np.tanh(qd / 0.02)


def demo_logs(
    seed: int = 0,
    fit_minutes: float = 20.0,
    validation_minutes: float = 10.0,
    plant: TwoNodePlant | None = None,
    T0: float = 45.0,
    robot=None,
) -> dict:
    """The neck-pitch actuator's log: fit part, unseen validation part, and the plant's truth."""
    plant = plant or TwoNodePlant()
    rng = np.random.default_rng(seed)
    robot = robot or load_robot()
    seconds = 60.0 * (fit_minutes + validation_minutes)
    t, q, qd, qdd = head_motion_program(seconds, rng)
    tau = neck_torque_inverse_dynamics(robot, q, qd, qdd)[:, 0]  # neck pitch: the hot one
    out = plant.simulate(tau, T0, rng)
    log = ThermalLog(t, out["torque_Nm"], out["measured_C"])
    n_fit = int(round(60.0 * fit_minutes / DT))
    return {
        "fit": log.slice(0, n_fit),
        "validation": log.slice(n_fit, len(log)),
        "truth_winding_C": out["winding_C"],
        "truth_housing_C": out["housing_C"],
        "neck_pitch_rad": q[:, 0],
        "n_fit": n_fit,
        "plant": asdict(plant),
    }

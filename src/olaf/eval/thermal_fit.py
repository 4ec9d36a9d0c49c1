"""Thermal model fit (paper "Thermal Model and Reward" and "Thermal Model Evaluation").

The model is dT/dt = -alpha (T - T_ambient) + beta tau^2 (paper eq. temp_model), discretised by
explicit Euler at the 50 Hz policy rate:

    T_{k+1} = T_k + dt (-alpha (T_k - T_ambient) + beta tau_k^2),   dt = 0.02 s.

Two least-squares fits of (alpha, beta, T_ambient) on that discretisation, from a log of torque
and temperature (CSV: ``time_s, torque_Nm, temperature_C``; a real robot log works as is):

- ``output`` (reported first; ``--method both``, the default, also fits ``equation``):
  minimise sum_k (T_hat_k - T_k)^2 where T_hat runs the Euler recursion
  from the log's first temperature (a nuisance parameter per continuous segment). Levenberg-
  Marquardt with exact forward sensitivities. This is the error the paper's validation measures
  (simulate from the measured start, compare), and it is immune to the sensor's quantisation.
- ``equation``: linear regression of (T_{k+1} - T_k) / dt on (1, T_k, tau_k^2). Exact on clean
  data, but with a 1 degC sensor at 50 Hz the per-step difference is mostly 0 with occasional
  +-50 degC/s jumps, and the quantisation error of T_k sits on both sides of the regression
  (errors in variables): alpha comes out biased high (see the demo's table).

``demo`` makes the paper's experiment in simulation: 30 minutes of neck-pitch torque from scripted
head motions (inverse dynamics of the MuJoCo model), a neck actuator whose thermal plant is richer
than the model (winding and housing nodes, copper resistance rising with temperature, torque
ripple, sensor noise, 1 degC quantisation as the actuator reports), fit on the first 20 minutes,
validate on the unseen last 10 starting at the measured temperature.
"""

from __future__ import annotations

import csv
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from olaf.config import count, positive

DT = 0.02  # s: the policy rate, 50 Hz (paper: "sampled at 50 Hz to match the policy rate")
COLUMNS = ("time_s", "torque_Nm", "temperature_C")
PAPER = {"alpha": 0.038, "beta": 0.377, "T_ambient": 43.94, "validation_mae_C": 1.87}


@dataclass
class ThermalParams:
    alpha: float  # 1/s
    beta: float  # degC / (s (N m)^2)
    T_ambient: float  # degC

    def rate(self, temperature, tau_sq):
        """dT/dt of the first-order model."""
        return -self.alpha * (temperature - self.T_ambient) + self.beta * tau_sq

    def steady_state(self, tau_sq: float) -> float:
        return self.T_ambient + self.beta / self.alpha * tau_sq


@dataclass
class ThermalLog:
    """A log at (ideally) 50 Hz: time (s), torque (N m), measured temperature (degC)."""

    time_s: np.ndarray
    torque: np.ndarray
    temperature: np.ndarray

    def __len__(self) -> int:
        return len(self.time_s)

    def slice(self, start: int, stop: int) -> ThermalLog:
        return ThermalLog(
            self.time_s[start:stop], self.torque[start:stop], self.temperature[start:stop]
        )


# ---------------------------------------------------------------------------------------------
# Logs


def read_log(path: str | Path) -> ThermalLog:
    """Read a CSV with the columns time_s, torque_Nm, temperature_C (any order, extra columns
    ignored)."""
    path = Path(path)
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(
                f"{path}: missing column(s) {missing}; a thermal log needs {list(COLUMNS)}"
            )
        rows = [[float(r[c]) for c in COLUMNS] for r in reader]
    if len(rows) < 10:
        raise ValueError(f"{path}: {len(rows)} rows; a fit needs a longer log")
    a = np.asarray(rows, dtype=np.float64)
    order = np.argsort(a[:, 0], kind="stable")
    return ThermalLog(a[order, 0], a[order, 1], a[order, 2])


def write_log(path: str | Path, log: ThermalLog) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for t, tau, temp in zip(log.time_s, log.torque, log.temperature, strict=True):
            w.writerow((f"{t:.4f}", f"{tau:.5f}", f"{temp:.3f}"))
    return path


def to_segments(log: ThermalLog, dt: float = DT, max_gap: float = 1.5) -> list[ThermalLog]:
    """Continuous pieces of the log on a uniform dt grid.

    A gap longer than ``max_gap * dt`` starts a new segment. A segment not already sampled at
    dt is resampled: torque linearly, temperature by holding the last reading (the sensor's
    quantised steps stay steps).
    """
    t = log.time_s
    breaks = np.flatnonzero(np.diff(t) > max_gap * dt) + 1
    out = []
    for seg in np.split(np.arange(len(t)), breaks):
        if len(seg) < 2:
            continue
        s = log.slice(seg[0], seg[-1] + 1)
        steps = np.diff(s.time_s)
        if np.all(np.abs(steps - dt) < 0.01 * dt):
            out.append(s)
            continue
        grid = np.arange(s.time_s[0], s.time_s[-1] + 0.5 * dt, dt)
        held = np.searchsorted(s.time_s, grid + 1e-6 * dt, side="right") - 1
        out.append(
            ThermalLog(grid, np.interp(grid, s.time_s, s.torque), s.temperature[held.clip(0)])
        )
    return out


# ---------------------------------------------------------------------------------------------
# The discretised model


def linear_recursion(a: float, x: np.ndarray, y0: float) -> np.ndarray:
    """y_0 = y0, y_{k+1} = a y_k + x_k: the n + 1 values for n inputs, without a Python loop.

    Within a block y_{s+i} = a^i (y_s + sum_{j<i} a^-(j+1) x_{s+j}); blocks keep a^-i finite.
    """
    x = np.asarray(x, dtype=np.float64)
    n = len(x)
    y = np.empty(n + 1)
    y[0] = y0
    if n == 0:
        return y
    if a <= 0.0:  # not a physical thermal model (alpha dt >= 1); plain loop, still correct
        for k in range(n):
            y[k + 1] = a * y[k] + x[k]
        return y
    log_a = math.log(a)
    block = n if log_a == 0.0 else max(1, min(n, int(300.0 / abs(log_a))))
    for s in range(0, n, block):
        xb = x[s : s + block]
        i = np.arange(1, len(xb) + 1)
        partial = np.cumsum(xb * np.exp(-log_a * i))
        y[s + 1 : s + 1 + len(xb)] = np.exp(log_a * i) * (y[s] + partial)
    return y


def euler_simulate(
    params: ThermalParams, tau_sq: np.ndarray, T0: float, dt: float = DT
) -> np.ndarray:
    """T_hat over a log of n samples: T_hat_0 = T0, then explicit Euler with tau_k^2 held."""
    a = 1.0 - params.alpha * dt
    x = dt * (params.alpha * params.T_ambient + params.beta * np.asarray(tau_sq)[:-1])
    return linear_recursion(a, x, T0)


def fit_equation_error(segments: list[ThermalLog], dt: float = DT) -> ThermalParams:
    """Linear least squares of (T_{k+1} - T_k)/dt = alpha T_amb - alpha T_k + beta tau_k^2."""
    X, y = [], []
    for s in segments:
        T, u = s.temperature, s.torque**2
        X.append(np.stack((np.ones(len(T) - 1), T[:-1], u[:-1]), axis=1))
        y.append(np.diff(T) / dt)
    c, *_ = np.linalg.lstsq(np.concatenate(X), np.concatenate(y), rcond=None)
    alpha = -c[1]
    t_amb = c[0] / alpha if alpha != 0 else float("nan")
    return ThermalParams(float(alpha), float(c[2]), float(t_amb))


def _simulate_with_sensitivities(p: np.ndarray, segments, dt: float):
    """Residuals (T_hat - T) of all segments and their Jacobian w.r.t. (alpha, beta, T_amb,
    T0 of each segment), from the exact forward sensitivities of the Euler recursion."""
    alpha, beta, t_amb = p[:3]
    a = 1.0 - alpha * dt
    res, jac = [], []
    m = len(segments)
    for i, s in enumerate(segments):
        u = s.torque[:-1] ** 2
        T_hat = linear_recursion(a, dt * (alpha * t_amb + beta * u), p[3 + i])
        J = np.zeros((len(T_hat), 3 + m))
        J[:, 0] = linear_recursion(a, -dt * (T_hat[:-1] - t_amb), 0.0)
        J[:, 1] = linear_recursion(a, dt * u, 0.0)
        J[:, 2] = linear_recursion(a, np.full(len(u), alpha * dt), 0.0)
        J[:, 3 + i] = a ** np.arange(len(T_hat))
        res.append(T_hat - s.temperature)
        jac.append(J)
    return np.concatenate(res), np.concatenate(jac)


def fit_output_error(
    segments: list[ThermalLog],
    dt: float = DT,
    init: ThermalParams | None = None,
    iterations: int = 100,
) -> tuple[ThermalParams, dict]:
    """Least squares of the simulated temperature against the measured one (Levenberg-
    Marquardt). Each segment's start temperature is fitted too (the sensor's first reading is
    off by up to half a quantum)."""
    if init is None:
        init = fit_equation_error(segments, dt)
        if not (1e-5 < init.alpha < 0.5 / dt and init.beta > 0 and math.isfinite(init.T_ambient)):
            t_all = np.concatenate([s.temperature for s in segments])
            init = ThermalParams(0.01, 0.1, float(t_all.min()))
    p = np.array(
        [init.alpha, init.beta, init.T_ambient] + [float(s.temperature[0]) for s in segments]
    )
    r, J = _simulate_with_sensitivities(p, segments, dt)
    cost, lam = float(r @ r), 1e-3
    it = 0
    for it in range(iterations):  # noqa: B007 (reported)
        g, H = J.T @ r, J.T @ J
        step = np.linalg.solve(H + lam * np.diag(np.diag(H) + 1e-12), -g)
        trial = p + step
        if not (0.0 < trial[0] < 1.0 / dt):  # keep the Euler recursion stable and physical
            lam *= 10.0
            continue
        r_t, J_t = _simulate_with_sensitivities(trial, segments, dt)
        cost_t = float(r_t @ r_t)
        if cost_t < cost:
            converged = (cost - cost_t) < 1e-10 * max(cost, 1e-12)
            p, r, J, cost, lam = trial, r_t, J_t, cost_t, max(lam / 10.0, 1e-9)
            if converged or np.max(np.abs(step) / (np.abs(p) + 1e-9)) < 1e-9:
                break
        else:
            lam *= 10.0
            if lam > 1e12:
                break
    info = {
        "iterations": it + 1,
        "rmse_C": math.sqrt(cost / len(r)),
        "segment_T0_C": p[3:].tolist(),
    }
    return ThermalParams(float(p[0]), float(p[1]), float(p[2])), info


def fit(log: ThermalLog, method: str = "output", dt: float = DT) -> tuple[ThermalParams, dict]:
    """(alpha, beta, T_ambient) from a log; ``method`` 'output' or 'equation'."""
    segments = to_segments(log, dt)
    if not segments:
        raise ValueError("no continuous segment of at least two samples in the log")
    if method == "equation":
        params = fit_equation_error(segments, dt)
        pred = np.concatenate(
            [euler_simulate(params, s.torque**2, s.temperature[0], dt) for s in segments]
        )
        meas = np.concatenate([s.temperature for s in segments])
        return params, {"rmse_C": float(np.sqrt(np.mean((pred - meas) ** 2)))}
    if method == "output":
        return fit_output_error(segments, dt)
    raise ValueError(f"unknown fit method {method!r} (output or equation)")


def validate(params: ThermalParams, log: ThermalLog, dt: float = DT) -> dict:
    """Simulate over ``log`` from its first measured temperature (the paper's protocol)."""
    segments = to_segments(log, dt)
    pred = [euler_simulate(params, s.torque**2, float(s.temperature[0]), dt) for s in segments]
    meas = np.concatenate([s.temperature for s in segments])
    err = np.concatenate(pred) - meas
    return {
        "mae_C": float(np.mean(np.abs(err))),
        "rmse_C": float(np.sqrt(np.mean(err**2))),
        "max_abs_C": float(np.max(np.abs(err))),
        "predicted": np.concatenate(pred),
        "time_s": np.concatenate([s.time_s for s in segments]),
        "measured": meas,
    }


# ---------------------------------------------------------------------------------------------
# The demo: a richer simulated neck actuator driven by realistic head motions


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
    import mujoco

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
    from olaf.robot import load_robot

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


# ---------------------------------------------------------------------------------------------
# The experiment


def run(args) -> dict:
    """``python -m olaf.eval thermal-fit [log.csv] [--validate val.csv] [--demo]``."""
    from olaf.eval import report

    result: dict = {"experiment": "thermal-fit", "dt_s": DT, "paper": PAPER}
    truth = None
    if args.demo:
        logs = demo_logs(
            seed=args.seed, fit_minutes=args.fit_minutes, validation_minutes=args.validation_minutes
        )
        out_dir = Path(args.log_dir)
        fit_csv = write_log(out_dir / "thermal_fit_demo_fit.csv", logs["fit"])
        val_csv = write_log(out_dir / "thermal_fit_demo_validation.csv", logs["validation"])
        fit_log, val_log = logs["fit"], logs["validation"]
        truth = logs["truth_winding_C"][logs["n_fit"] :]
        result["demo"] = {
            "seed": args.seed,
            "plant": logs["plant"],
            "fit_csv": str(fit_csv),
            "validation_csv": str(val_csv),
            "torque_source": "MuJoCo inverse dynamics of scripted head motions (neck pitch)",
        }
        if args.repeats > 1:
            result["demo"]["repeats"] = demo_repeats(args)
    else:
        if not args.log:
            raise SystemExit("thermal-fit: give a log CSV or --demo")
        fit_log = read_log(args.log)
        val_log = read_log(args.validate) if args.validate else None
        result["log"] = str(args.log)
        result["validation_log"] = str(args.validate) if args.validate else None

    methods = ["output", "equation"] if args.method == "both" else [args.method]
    result["fits"] = {}
    for m in methods:
        params, info = fit(fit_log, m)
        entry = {**asdict(params), "fit_rmse_C": info["rmse_C"], "fit_minutes": _minutes(fit_log)}
        if val_log is not None:
            v = validate(params, val_log)
            entry.update({k: v[k] for k in ("mae_C", "rmse_C", "max_abs_C")})
            entry["validation_minutes"] = _minutes(val_log)
            if truth is not None:
                entry["mae_vs_true_winding_C"] = float(np.mean(np.abs(v["predicted"] - truth)))
        result["fits"][m] = entry
    if val_log is not None:
        table1 = ThermalParams(PAPER["alpha"], PAPER["beta"], PAPER["T_ambient"])
        v = validate(table1, val_log)
        result["table_I_on_this_validation"] = {k: v[k] for k in ("mae_C", "rmse_C")}

    print(table(result))
    if "repeats" in result.get("demo", {}):
        r = result["demo"]["repeats"]
        mae = np.array(r["mae_C"])
        print(
            f"output-error fit over {len(mae)} demo seeds: validation MAE {mae.mean():.2f} ± "
            f"{mae.std():.2f} C (min {mae.min():.2f}, max {mae.max():.2f})"
        )
    report.write_json(result, args.json)
    if not args.no_figure:
        fig_path = plot(result, fit_log, val_log, truth, methods[0], args.figure)
        result["figure"] = str(fig_path)
        print(f"figure: {fig_path}")
    return result


def demo_repeats(args) -> dict:
    """The demo with other head-motion and noise seeds: how much the MAE depends on the log."""
    from olaf.robot import load_robot

    robot = load_robot()
    out = {"seeds": [], "mae_C": [], "alpha": [], "beta": [], "T_ambient": []}
    for seed in range(args.seed, args.seed + args.repeats):
        logs = demo_logs(seed, args.fit_minutes, args.validation_minutes, robot=robot)
        params, _ = fit(logs["fit"], "output")
        out["seeds"].append(seed)
        out["mae_C"].append(validate(params, logs["validation"])["mae_C"])
        for k in ("alpha", "beta", "T_ambient"):
            out[k].append(getattr(params, k))
    return out


def _minutes(log: ThermalLog) -> float:
    return float((log.time_s[-1] - log.time_s[0] + DT) / 60.0)


def table(result: dict) -> str:
    from olaf.eval.report import format_table

    rows = [
        [
            "paper (Table I, hardware)",
            PAPER["alpha"],
            PAPER["beta"],
            PAPER["T_ambient"],
            "",
            PAPER["validation_mae_C"],
        ]
    ]
    for m, e in result["fits"].items():
        rows.append(
            [
                f"fit: {m} error",
                e["alpha"],
                e["beta"],
                e["T_ambient"],
                e["fit_rmse_C"],
                e.get("mae_C", ""),
            ]
        )
    if "table_I_on_this_validation" in result:
        rows.append(
            [
                "Table I params on this log",
                PAPER["alpha"],
                PAPER["beta"],
                PAPER["T_ambient"],
                "",
                result["table_I_on_this_validation"]["mae_C"],
            ]
        )
    return format_table(
        [
            "model",
            "alpha (1/s)",
            "beta (C/s/Nm^2)",
            "T_ambient (C)",
            "fit RMSE (C)",
            "validation MAE (C)",
        ],
        rows,
        title="Thermal model fit (explicit Euler, 50 Hz)",
    )


def plot(result, fit_log, val_log, truth, method, path):
    from olaf.eval import report

    plt = report.pyplot()
    params = ThermalParams(*(result["fits"][method][k] for k in ("alpha", "beta", "T_ambient")))
    rows = 3 if val_log is not None else 2
    fig, ax = plt.subplots(rows, 1, figsize=(9, 2.6 * rows), constrained_layout=True)
    if val_log is not None:
        v = validate(params, val_log)
        tm = (v["time_s"] - v["time_s"][0]) / 60.0
        ax[0].plot(
            tm,
            v["measured"],
            color="tab:green",
            lw=0.8,
            drawstyle="steps-post",
            label="measured (whole degrees)",
        )
        if truth is not None:
            ax[0].plot(tm, truth, color="0.3", lw=0.6, label="true winding (plant)")
        ax[0].plot(tm, v["predicted"], color="magenta", lw=1.3, label="predicted")
        ax[0].set_title(
            f"Validation on an unseen {_minutes(val_log):.0f} min log: MAE {v['mae_C']:.2f} °C "
            f"(paper: {PAPER['validation_mae_C']} °C)"
        )
        ax[0].set_ylabel("T (°C)")
        ax[0].legend(loc="upper right", fontsize=8)
    f_ax = ax[-2]
    segs = to_segments(fit_log)
    for i, s in enumerate(segs):
        pred = euler_simulate(params, s.torque**2, s.temperature[0])
        tm = (s.time_s - fit_log.time_s[0]) / 60.0
        f_ax.plot(
            tm, s.temperature, color="tab:green", lw=1.0, label="measured" if i == 0 else None
        )
        f_ax.plot(tm, pred, color="magenta", lw=1.0, label="fitted model" if i == 0 else None)
    f_ax.set_title(
        f"Fit ({method} error) on {_minutes(fit_log):.0f} min: alpha {params.alpha:.4f}, "
        f"beta {params.beta:.3f}, T_amb {params.T_ambient:.2f}"
    )
    f_ax.set_ylabel("T (°C)")
    f_ax.legend(loc="upper right", fontsize=8)
    both_t = np.concatenate([fit_log.time_s] + ([val_log.time_s] if val_log is not None else []))
    both_tau = np.concatenate([fit_log.torque] + ([val_log.torque] if val_log is not None else []))
    k = max(1, int(round(1.0 / DT)))  # 1 s means: the raw 50 Hz trace is a solid band
    m = len(both_tau) // k * k
    ax[-1].plot(
        (both_t[:m:k] - both_t[0]) / 60.0,
        (both_tau[:m] ** 2).reshape(-1, k).mean(1),
        color="tab:blue",
        lw=0.8,
    )
    if val_log is not None:
        ax[-1].axvline((val_log.time_s[0] - both_t[0]) / 60.0, color="k", ls="--", lw=0.8)
    ax[-1].set_ylabel("tau² (N² m², 1 s mean)")
    ax[-1].set_xlabel("time (min)")
    ax[-1].set_title("Neck-pitch squared torque (fit | validation)")
    return report.save_figure(fig, path, "thermal_fit")


def add_arguments(p) -> None:
    p.add_argument("log", nargs="?", help="CSV log with time_s, torque_Nm, temperature_C")
    p.add_argument("--validate", help="CSV log to validate on (simulated from its first reading)")
    p.add_argument(
        "--demo",
        action="store_true",
        help="generate 20 + 10 min from a simulated neck actuator (richer plant)",
    )
    p.add_argument(
        "--method",
        choices=("output", "equation", "both"),
        default="both",
        help="least-squares error to minimise (default: both, output first)",
    )
    p.add_argument("--fit-minutes", type=positive, default=20.0)
    p.add_argument("--validation-minutes", type=positive, default=10.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--repeats",
        type=count,
        default=1,
        help="--demo: also fit this many seeds (from --seed) and report the spread",
    )
    p.add_argument("--log-dir", default="runs/eval", help="where --demo writes its CSV logs")

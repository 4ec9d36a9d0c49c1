"""Thermal model fit (paper "Thermal Model and Reward" and "Thermal Model Evaluation"): the model,
its Euler discretisation and two least-squares fits of its parameters.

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

The log and its segments are ``olaf.eval.thermal_log``; ``python -m olaf.eval thermal-fit`` runs
the fit on a log or on the demo (``olaf.eval.thermal_fit_experiment``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from olaf.eval.thermal_log import DT, ThermalLog, to_segments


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

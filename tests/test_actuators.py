"""The actuator pipeline's math, run through the same fused warp kernel the simulator launches."""

import math

import numpy as np
import pytest
import torch
import warp as wp
from scipy.optimize import brentq

from olaf.actuators import (
    PARAM_NAMES,
    ActuatorIndex,
    ActuatorPipeline,
    action_to_target,
    lowpass_alpha,
    lowpass_gain,
    pipeline_params,
)

DT = 1.0 / 600.0


class Bench:
    """A pipeline on Warp's CPU device whose joint positions and velocities the test sets."""

    def __init__(self, n_act=1, num_worlds=1, decimation=12, cutoff=37.5, **params):
        p = dict(kp=10.0, kd=0.0, tau_max=1e3, vel_derate=1e9, vel_max=1e9)
        p.update(thermal_alpha=0.038, thermal_beta=0.377, thermal_T_ambient=43.94)
        p.update(params)
        arrays = {
            k: np.broadcast_to(np.asarray(v, dtype=np.float64), (n_act,)) for k, v in p.items()
        }
        idx = np.arange(n_act)
        self.pipe = ActuatorPipeline(
            arrays, ActuatorIndex(idx, idx, idx), num_worlds, DT, "cpu", decimation, cutoff
        )
        self.qpos = wp.zeros((num_worlds, n_act), dtype=float, device="cpu")
        self.qvel = wp.zeros((num_worlds, n_act), dtype=float, device="cpu")
        self.ctrl = wp.zeros((num_worlds, n_act), dtype=float, device="cpu")
        self.q, self.qd = wp.to_torch(self.qpos), wp.to_torch(self.qvel)
        self.all = torch.arange(num_worlds)

    def substep(self, k):
        self.pipe.launch(k, self.qpos, self.qvel, self.ctrl)
        return wp.to_torch(self.ctrl).clone()


def test_first_order_hold_reaches_new_target_at_last_substep():
    b = Bench(cutoff=None)  # no low-pass: the filtered target is the hold's output
    b.pipe.reset(b.all, torch.zeros(1, 1))
    b.pipe.targets[:] = 1.2
    for k in range(12):
        b.substep(k)
        assert b.pipe.filtered_target.item() == pytest.approx((k + 1) / 12 * 1.2, abs=1e-6)
    # The next policy step without a new target holds exactly.
    for k in range(12):
        b.substep(k)
        assert b.pipe.filtered_target.item() == pytest.approx(1.2, abs=1e-7)


def test_pd_torque_uses_filtered_target_position_and_velocity():
    b = Bench(cutoff=None, kp=20.0, kd=0.5)
    b.pipe.reset(b.all, torch.full((1, 1), 0.4))
    b.q[:] = 0.1
    b.qd[:] = -2.0
    tau = b.substep(0)
    assert tau.item() == pytest.approx(20.0 * (0.4 - 0.1) - 0.5 * (-2.0), rel=1e-6)
    assert b.pipe.torque.item() == tau.item()


def test_lowpass_gain_at_cutoff_is_minus_3db_within_zoh_error():
    # decimation 1: each launch takes a new 600 Hz sample, so the filter sees the sinusoid itself.
    fc, n = 37.5, 1200
    b = Bench(decimation=1, cutoff=fc)
    b.pipe.reset(b.all, torch.zeros(1, 1))
    t = np.arange(n) * DT
    u = np.sin(2 * np.pi * fc * t)
    y = np.empty(n)
    for i in range(n):
        b.pipe.targets[:] = float(u[i])
        b.substep(0)
        y[i] = b.pipe.filtered_target.item()
    # Steady-state amplitude by least squares on the second half.
    half = slice(n // 2, n)
    basis = np.stack([np.sin(2 * np.pi * fc * t[half]), np.cos(2 * np.pi * fc * t[half])], 1)
    coef, *_ = np.linalg.lstsq(basis, y[half], rcond=None)
    gain = float(np.hypot(*coef))
    assert gain == pytest.approx(lowpass_gain(fc, fc, DT), abs=2e-4)  # the kernel is that filter
    # ZOH discretisation puts 0.7117 (-2.95 dB) at fc: within 0.005 of 1/sqrt(2), and the -3 dB
    # point at 37.9 Hz, within 2 % of the cut-off.
    assert abs(gain - 1 / math.sqrt(2)) < 0.005
    f3db = brentq(lambda f: lowpass_gain(f, fc, DT) - 1 / math.sqrt(2), 1.0, 299.0)
    assert abs(f3db / fc - 1) < 0.02
    assert lowpass_alpha(fc, DT) == pytest.approx(1 - math.exp(-2 * math.pi * fc * DT))


def test_lowpass_has_unit_dc_gain():
    b = Bench(decimation=1)
    b.pipe.reset(b.all, torch.zeros(1, 1))
    b.pipe.targets[:] = 1.0
    for _ in range(120):  # 0.2 s = 47 time constants
        b.substep(0)
    assert b.pipe.filtered_target.item() == pytest.approx(1.0, abs=1e-6)


def test_torque_limit_and_speed_derate_in_motoring_direction_only():
    # tau_max 20 N m, derate from 10 rad/s to zero at 30 rad/s; PD saturates (kp huge, kd 0).
    qd = torch.tensor([-50.0, 0.0, 10.0, 20.0, 30.0, 40.0])
    b = Bench(n_act=6, cutoff=None, kp=1e4, tau_max=20.0, vel_derate=10.0, vel_max=30.0)
    b.qd[0] = qd
    b.pipe.reset(b.all, torch.full((1, 6), 10.0))  # far above q = 0: positive torque
    tau = b.substep(0)[0]
    # Braking (qd < 0) keeps 20; motoring: 20 up to 10 rad/s, 10 at 20 rad/s, 0 from 30 rad/s.
    assert torch.allclose(tau, torch.tensor([20.0, 20.0, 20.0, 10.0, 0.0, 0.0]), atol=1e-4)
    b.pipe.reset(b.all, torch.full((1, 6), -10.0))  # negative torque: mirror image
    tau = b.substep(0)[0]
    assert torch.allclose(tau, torch.tensor([0.0, -20.0, -20.0, -20.0, -20.0, -20.0]), atol=1e-4)
    b.qd[0] = -qd
    tau = b.substep(0)[0]
    assert torch.allclose(tau, torch.tensor([-20.0, -20.0, -20.0, -10.0, 0.0, 0.0]), atol=1e-4)


def test_robot_params_without_torque_speed_curve_are_not_derated(robot):
    p = pipeline_params(robot)
    assert set(p) == set(PARAM_NAMES)
    assert np.all(np.isfinite(p["vel_max"])) and np.all(p["vel_max"] > p["vel_derate"] - 1e-9)
    b = Bench(cutoff=None, kp=1e4, tau_max=5.0, vel_derate=1e9, vel_max=1e9)
    b.qd[:] = 100.0
    b.pipe.reset(b.all, torch.full((1, 1), 10.0))
    assert b.substep(0).item() == pytest.approx(5.0)


def test_thermal_model_matches_closed_form_for_constant_torque():
    # World 0: the paper's neck fit (Table I); world 1: a slow big motor. tau = kp (3 - 0) = 3 N m.
    b = Bench(num_worlds=2, kp=1.0)
    b.pipe.params["thermal_alpha"][1] = 0.01
    b.pipe.params["thermal_beta"][1] = 0.005
    b.pipe.params["thermal_T_ambient"][1] = 35.0
    b.pipe.reset(b.all, torch.full((2, 1), 3.0), temperature=torch.tensor([[50.0], [20.0]]))
    alpha, beta, amb = (b.pipe.params[k][:, 0].double().numpy() for k in PARAM_NAMES[5:])
    t_ss = amb + beta * 9.0 / alpha
    seconds, policy_dt = 30.0, 12 * DT
    steps = int(round(seconds / policy_dt))
    for n in range(steps):
        for k in range(12):
            b.substep(k)
        if n == steps - 1:
            rate = b.pipe.temperature_rate[:, 0].double().numpy()
    closed = t_ss + (np.array([50.0, 20.0]) - t_ss) * np.exp(-alpha * seconds)
    temp = b.pipe.temperature[:, 0].double().numpy()
    assert temp[0] > 90.0 and temp[1] > 20.0  # heats toward 133 degC and 39.5 degC
    # Exact per-substep step: only float32 round-off remains (~5e-5 degC after 18k substeps);
    # explicit Euler at 600 Hz would be 1e-3 degC off for the neck.
    np.testing.assert_allclose(temp, closed, atol=2e-4)
    before = t_ss + (np.array([50.0, 20.0]) - t_ss) * np.exp(-alpha * (seconds - policy_dt))
    np.testing.assert_allclose(rate, (closed - before) / policy_dt, rtol=2e-3, atol=2e-3)
    assert torch.allclose(b.pipe.torque_sq_mean, torch.full((2, 1), 9.0))


def test_action_is_scaled_offset_around_default_pose():
    q0 = torch.tensor([0.1, -0.4, 0.8])
    scale = torch.tensor([0.5, 0.25, 1.0])
    a = torch.tensor([[1.0, -2.0, 0.0]])
    assert torch.allclose(action_to_target(a, q0, scale), torch.tensor([[0.6, -0.9, 0.8]]))

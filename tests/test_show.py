"""Show functions (paper, "Show Functions"): the linkages close, the fitted maps are as accurate as
reported, the servo loops run in actuator space, and the jaw feedforward beats the costume."""

import math

import mujoco
import numpy as np
import pytest

from olaf.runtime.costume import CostumeModel, fit_jaw_feedforward
from olaf.runtime.jaw_bench import bench_model, measure_jaw_holding_torque, run_bench, track_jaw
from olaf.runtime.linkages import ARM_LINKAGE, EYE_PITCH_LINKAGE, EYELID_LINKAGE, JAW_LINKAGE
from olaf.runtime.mechanisms import (
    EYEBROW,
    JAW,
    LEFT_EYE_YAW,
    RIGHT_EYE_YAW,
    SHOW_JOINTS,
    ShowMechanisms,
    forward_kinematics,
    upper_jaw_angle,
)
from olaf.runtime.show import ServoGains, ShowController
from olaf.runtime.show_maps import (
    DEFAULT_REGION,
    REPORTED_FIT_ERROR,
    fit_report,
    fit_show_maps,
    grid_samples,
    region_from_robot,
    uniform_samples,
)

FOUR_BARS = (EYE_PITCH_LINKAGE, EYELID_LINKAGE)
JAW_SAMPLES = np.linspace(0.01, 0.59, 15)  # the jaw range, clear of its hard stops


@pytest.fixture(scope="module")
def region(robot):
    return region_from_robot(robot)


@pytest.fixture(scope="module")
def maps(region):
    return fit_show_maps(region)


def test_functional_region_is_the_mjcf_joint_range(region):
    assert region == DEFAULT_REGION


def test_arm_loop_closes_and_forward_kinematics_inverts_it(region):
    f = uniform_samples(region, ("left_shoulder_swing", "left_shoulder_pitch"), 500, seed=7)
    a1, a2 = ARM_LINKAGE.actuator(f[:, 0], f[:, 1])
    assert np.all(np.isfinite(a2))
    np.testing.assert_array_equal(a1, f[:, 0])  # arm swing maps directly to actuator 1
    # closing the loop: the coupler keeps its arc
    v, w2 = ARM_LINKAGE.coupler_point(f[:, 0], f[:, 1]), ARM_LINKAGE.crank_point(a2)
    arc = np.arccos(np.clip((v * w2).sum(1), -1, 1))
    np.testing.assert_allclose(arc, ARM_LINKAGE.gamma, atol=1e-9)
    # forward kinematics (actuators -> swing, pitch) recovers the functional pose
    s, p = ARM_LINKAGE.functional(a1, a2)
    np.testing.assert_allclose(np.c_[s, p], f, atol=1e-9)
    # the rest pose is an assembly: zero functional <-> zero actuator
    assert abs(ARM_LINKAGE.actuator([0.0], [0.0])[1][0]) < 1e-9


def test_arm_pitch_is_coupled_through_both_actuators(region):
    """Pitch depends on actuator 2 AND on actuator 1 (the spherical 5-bar's coupling)."""
    _, p0 = ARM_LINKAGE.functional([0.0], [0.5])
    _, p1 = ARM_LINKAGE.functional([0.5], [0.5])
    assert abs(p1[0] - p0[0]) > 0.1


def test_arm_has_no_singularity_in_the_functional_region(region):
    f = grid_samples(region, ("left_shoulder_swing", "left_shoulder_pitch"), 41)
    _, a2 = ARM_LINKAGE.actuator(f[:, 0], f[:, 1])
    fk, ik = ARM_LINKAGE.transmission(f[:, 0], f[:, 1], a2)
    assert fk.min() > 0.4 and ik.min() > 0.4  # docs/runtime.md: both >= 0.4


@pytest.mark.parametrize("link", FOUR_BARS + (JAW_LINKAGE,), ids=lambda link: link.name)
def test_four_bars_close_and_invert(link, region):
    lo, hi = (0.0, 0.6) if link is JAW_LINKAGE else region[link.name]
    if link is JAW_LINKAGE:  # input: the lower jaw (actuator); output: the upper jaw
        theta = np.linspace(lo, hi, 101)
        phi = link.functional(theta)
    else:
        phi = np.linspace(lo, hi, 101)
        theta = link.actuator(phi)
    assert np.all(np.isfinite(theta)) and np.all(np.isfinite(phi))
    P, Q = link.joints(theta, phi)
    np.testing.assert_allclose(np.linalg.norm(P - Q, axis=1), link.coupler, atol=1e-12)
    np.testing.assert_allclose(link.functional(theta), phi, atol=1e-9)
    np.testing.assert_allclose(link.actuator(phi), theta, atol=1e-9)
    mu = np.degrees(link.transmission_angle(theta, phi))
    assert mu.min() > 35 and mu.max() < 145  # far from the dead points


def test_upper_jaw_follows_the_lower_jaw():
    up = upper_jaw_angle(np.array([0.0, 0.3, 0.6]))
    assert abs(up[0]) < 1e-9 and 0 < up[1] < up[2] < 0.6  # lifts, by a fraction of the opening


def test_scalar_and_batched_loop_closures_agree():
    for s, p, a2 in ((0.3, 0.7, 0.2), (-1.0, -0.4, 1.1)):
        batched = [float(np.asarray(x)) for x in ARM_LINKAGE.residual(s, p, a2)]
        np.testing.assert_allclose(ARM_LINKAGE.residual_scalar(s, p, a2), batched, atol=1e-12)
    for link in FOUR_BARS:
        batched = [float(np.asarray(x)) for x in link.residual(0.3, -0.2)]
        np.testing.assert_allclose(link.residual_scalar(0.3, -0.2), batched, atol=1e-15)


def test_the_costume_torque_in_plain_floats_is_the_batched_one():
    """The 600 Hz path's scalar twin (``torque_at``) of the costume model, across the jaw's range
    and past the wrinkle onset, where the folding term starts."""
    costume = CostumeModel()
    q = np.linspace(-0.1, 0.7, 33)
    scalar = [costume.torque_at(float(x)) for x in q]
    np.testing.assert_allclose(scalar, costume.torque(q), atol=1e-12, rtol=0)
    assert (q > costume.wrinkle_onset).any() and (q < costume.wrinkle_onset).any()


def test_mechanism_jacobian_matches_finite_differences(region):
    mech = ShowMechanisms()
    q = np.array([0.4, 0.6, -0.7, 0.1, 0.2, 0.05, 0.3, -0.3, 0.2, 0.7])
    mech.reset(q)
    a, _, J = mech.state(q, np.zeros(10))
    J = J.dense()
    eps = 1e-6
    for j in range(10):
        dq = np.zeros(10)
        dq[j] = eps
        fresh = ShowMechanisms()
        fresh.reset(q + dq)
        a_plus, _, _ = fresh.state(q + dq, np.zeros(10))
        np.testing.assert_allclose((a_plus - a) / eps, J[:, j], atol=1e-5)


def test_maps_have_the_papers_form(maps):
    assert maps.arm_a2.degree == 3 and maps.arm_a2.inputs == ("swing", "pitch")
    assert maps.eye_pitch.degree == 1 and maps.eyelid.degree == 1
    f = np.array([0.5, 0.3, -0.2, 0.9, 0.4, 0.1, 0.3, -0.4, 0.2, 0.6])
    a = maps.to_actuator(f)
    direct = [0, 2, JAW, EYEBROW, LEFT_EYE_YAW, RIGHT_EYE_YAW]
    np.testing.assert_array_equal(a[direct], f[direct])  # arm swing and the direct drives
    assert a[1] != f[1] and a[3] != f[3]


def test_fits_are_within_the_reported_error(region):
    """On a fit from other samples and a dense grid, the functional error stays under the numbers
    docs/runtime.md reports, and is not trivially small (the mechanisms are not linear)."""
    maps = fit_show_maps(region, seed=11)
    report = fit_report(maps)
    for name, bound in REPORTED_FIT_ERROR.items():
        err = report[name]
        assert err.functional_max <= bound, (name, err)
        assert err.functional_max > 0.2 * bound, (name, err)
        assert err.functional_rms < err.functional_max


def test_first_order_is_not_enough_for_the_arm(region):
    """Why the arm needs its cubic: a linear map is several times worse."""
    linear = fit_show_maps(region, arm_degree=1)
    assert fit_report(linear)["arm_2"].functional_max > 3 * REPORTED_FIT_ERROR["arm_2"]


@pytest.fixture(scope="module")
def bench_ctrl(robot, maps):
    model = bench_model(robot, gravity=False)
    return ShowController(model, maps, ServoGains.from_robot(robot))


def test_pd_in_actuator_space_reaches_functional_targets(bench_ctrl, maps, region):
    """Without gravity the servo loops settle where the fitted map says; the functional error
    is the map's own error at that pose."""
    ctrl = bench_ctrl
    data = mujoco.MjData(ctrl.model)
    ctrl.reset(data)
    target = np.array([0.8, 1.0, -0.9, 0.6, 0.4, 0.2, -0.3, 0.3, -0.3, 0.9])
    q, _ = run_bench(ctrl, data, np.repeat(target[None], 150, axis=0))  # 3 s to settle
    exact = forward_kinematics(maps.to_actuator(target))
    np.testing.assert_allclose(q[-1], exact, atol=2e-3)
    assert np.abs(q[-1] - target).max() < REPORTED_FIT_ERROR["arm_2"]


def test_sparse_jacobian_is_its_dense_matrix():
    mech = ShowMechanisms()
    q = np.array([0.4, 0.6, -0.7, 0.1, 0.2, 0.05, 0.3, -0.3, 0.2, 0.7])
    mech.reset(q)
    v = np.arange(1.0, 11.0)
    _, a_dot, J = mech.state(q, v)
    np.testing.assert_allclose(a_dot, J.dense() @ v)
    np.testing.assert_allclose(J.apply_transpose(v), J.dense().T @ v)


def test_show_controller_refuses_position_servos(robot, maps):
    with pytest.raises(ValueError, match="must be a motor"):
        ShowController(robot.model, maps, ServoGains.from_robot(robot))


@pytest.fixture(scope="module")
def jaw_data(robot):
    costume = CostumeModel()
    q, tau = measure_jaw_holding_torque(robot, costume, JAW_SAMPLES)
    ff, rms = fit_jaw_feedforward(q, tau)
    return costume, q, tau, ff, rms


def test_holding_torque_opposes_the_costume(jaw_data):
    costume, q, tau, _, _ = jaw_data
    # the servo pushes against the fabric: closing near closed (tension), opening when wide
    # (wrinkling); the difference to -costume is the light jaw's own weight (< 0.01 N m)
    np.testing.assert_allclose(q, JAW_SAMPLES, atol=2e-3)  # it was held where sampled
    np.testing.assert_allclose(tau, -costume.torque(q), atol=0.01)
    assert tau[0] < -0.1 and tau[-1] > 0.1


def test_jaw_feedforward_fits_the_holding_torque(jaw_data):
    _, q, tau, ff, rms = jaw_data
    assert rms < 0.1 * np.ptp(tau)  # c0 + c1 q + c_cos cos q captures the curve
    # and the cosine term matters: a straight line leaves a clearly larger residual
    line = np.polyval(np.polyfit(q, tau, 1), q)
    assert np.sqrt(np.mean((line - tau) ** 2)) > 2 * rms


def test_jaw_feedforward_improves_tracking(robot, jaw_data):
    costume, _, _, ff, _ = jaw_data
    t = np.arange(0.0, 3.0, 0.02)
    # a spoken line: syllables (open-close at 2.5 Hz) with a pause, mouth shut at the end
    target = np.where(t < 2.0, 0.25 * (1 - np.cos(2 * math.pi * 2.5 * t)) * (t % 1.0 < 0.8), 0.0)
    err_pd = track_jaw(robot, costume, None, target) - target
    err_ff = track_jaw(robot, costume, ff, target) - target
    rms_pd, rms_ff = np.sqrt(np.mean(err_pd**2)), np.sqrt(np.mean(err_ff**2))
    assert rms_ff < 0.75 * rms_pd
    # holding the closed mouth: the tension pushes it open without feedforward
    closed_pd, closed_ff = abs(err_pd[-10:]).mean(), abs(err_ff[-10:]).mean()
    assert closed_pd > 0.03 and closed_ff < 0.25 * closed_pd


def test_show_joint_names_match_the_robot(robot):
    assert tuple(robot.groups["show"]) == SHOW_JOINTS

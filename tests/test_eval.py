"""olaf.eval: the paper's experiments in simulation.

The thermal fit recovers the parameters of data made by the first-order model exactly, stays
accurate under the sensor's 1 degC quantisation where the one-step regression does not, and
predicts a richer simulated actuator about as well as the paper's fit predicts the robot. Each
policy experiment runs end to end (table, JSON, figure) on tiny policies trained here for one
iteration: a smoke test of the pipeline, not a result.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from olaf.eval import metrics
from olaf.eval import thermal_fit as tf
from olaf.eval import thermal_log as tl
from olaf.eval import thermal_plant as tp

REPO = Path(__file__).resolve().parents[1]
TRUE = tf.ThermalParams(alpha=0.038, beta=0.377, T_ambient=43.94)  # paper Table I


def first_order_log(params, minutes=20.0, seed=0, T0=50.0) -> tl.ThermalLog:
    """Torque held for 1-10 s at random levels (head poses) with noise; T from the Euler model."""
    rng = np.random.default_rng(seed)
    n = int(minutes * 60 / tl.DT)
    levels = rng.uniform(-3.0, 3.0, size=n // 100 + 1)
    tau = np.repeat(levels, 100)[:n] + 0.2 * rng.standard_normal(n)
    T = tf.euler_simulate(params, tau**2, T0)
    return tl.ThermalLog(np.arange(n) * tl.DT, tau, T)


# ---------------------------------------------------------------------------------------------
# Thermal model fit


def test_linear_recursion_matches_the_loop():
    rng = np.random.default_rng(3)
    x = rng.normal(size=5000)
    for a in (0.99924, 0.5, 1.0):
        y = [1.5]
        for v in x:
            y.append(a * y[-1] + v)
        np.testing.assert_allclose(tf.linear_recursion(a, x, 1.5), y, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("method", ["equation", "output"])
def test_fit_recovers_first_order_parameters_exactly(method):
    params, _ = tf.fit(first_order_log(TRUE), method)
    assert params.alpha == pytest.approx(TRUE.alpha, rel=1e-6)
    assert params.beta == pytest.approx(TRUE.beta, rel=1e-6)
    assert params.T_ambient == pytest.approx(TRUE.T_ambient, rel=1e-6)


def test_output_error_survives_quantisation_where_equation_error_does_not():
    """With whole-degree readings at 50 Hz the one-step regression is biased (errors in
    variables); simulating the model against the readings is not."""
    log = first_order_log(TRUE, seed=1)
    rng = np.random.default_rng(2)
    log.temperature = np.round(log.temperature + 0.3 * rng.standard_normal(len(log)))
    out, _ = tf.fit(log, "output")
    eq, _ = tf.fit(log, "equation")
    assert out.alpha == pytest.approx(TRUE.alpha, rel=0.05)
    assert out.beta == pytest.approx(TRUE.beta, rel=0.05)
    assert out.T_ambient == pytest.approx(TRUE.T_ambient, abs=1.0)
    assert eq.alpha > 2 * TRUE.alpha  # the bias the module docstring explains


def test_csv_round_trip_gaps_and_resampling(tmp_path):
    log = first_order_log(TRUE, minutes=6.0)
    # Two sessions in one file, 30 s apart; the second logged at 100 Hz (the sensor holds).
    a, b = log.time_s < 120, log.time_s >= 150
    t2 = np.stack((log.time_s[b], log.time_s[b] + tl.DT / 2), 1).ravel()
    tau2 = np.repeat(log.torque[b], 2)
    T2 = np.repeat(log.temperature[b], 2)
    mixed = tl.ThermalLog(
        np.concatenate((log.time_s[a], t2)),
        np.concatenate((log.torque[a], tau2)),
        np.concatenate((log.temperature[a], T2)),
    )
    back = tl.read_log(tl.write_log(tmp_path / "log.csv", mixed))
    segs = tl.to_segments(back)
    assert len(segs) == 2 and segs[0].time_s[-1] < 120 and segs[1].time_s[0] >= 150
    assert len(segs[1]) == b.sum()  # back on the 50 Hz grid
    params, info = tf.fit(back, "output")
    assert params.alpha == pytest.approx(TRUE.alpha, rel=1e-3)
    assert len(info["segment_T0_C"]) == 2
    with pytest.raises(ValueError, match="missing column"):
        (tmp_path / "bad.csv").write_text("t,tau\n0,1\n")
        tl.read_log(tmp_path / "bad.csv")


@pytest.fixture(scope="module")
def demo(robot):
    return tp.demo_logs(seed=0, robot=robot)


def test_richer_plant_fit_predicts_unseen_ten_minutes_like_the_paper(demo):
    """Fit on 20 min of the two-node actuator, validate on the next 10 min from the measured
    start: MAE within 2.5 degC (paper on hardware: 1.87), and the fitted time constant between
    the plant's winding and housing modes."""
    params, _ = tf.fit(demo["fit"], "output")
    v = tf.validate(params, demo["validation"])
    assert v["mae_C"] < 2.5, v["mae_C"]
    assert len(demo["validation"]) == 10 * 60 / tl.DT and len(demo["fit"]) == 20 * 60 / tl.DT
    plant = tp.TwoNodePlant()
    A = np.array([[-plant.k_wh, plant.k_wh], [plant.k_hw, -(plant.k_hw + plant.k_ha)]])
    fast, slow = sorted(-1.0 / np.linalg.eigvals(A).real)
    assert fast < 1.0 / params.alpha < slow, (fast, 1 / params.alpha, slow)
    # The log looks like the actuator's: whole degrees, a realistic range, heavy-head torques.
    T = demo["fit"].temperature
    assert np.all(T == np.round(T)) and 44 <= T.min() and T.max() < 100
    assert 1.0 < np.mean(demo["fit"].torque ** 2) < 5.0


def test_head_motions_stay_in_the_standing_command_range():
    t, q, qd, qdd = tp.head_motion_program(120.0, np.random.default_rng(0))
    assert q[:, 0].min() >= -0.7 - 0.031 and q[:, 0].max() <= 0.4 + 0.031
    np.testing.assert_allclose(np.gradient(q[:, 1], tl.DT), qd[:, 1], atol=0.05)


def test_thermal_fit_cli_on_a_csv(tmp_path):
    tl.write_log(tmp_path / "fit.csv", first_order_log(TRUE, minutes=5.0))
    tl.write_log(tmp_path / "val.csv", first_order_log(TRUE, minutes=2.0, seed=5, T0=70.0))
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "olaf.eval",
            "thermal-fit",
            str(tmp_path / "fit.csv"),
            "--validate",
            str(tmp_path / "val.csv"),
            "--json",
            str(tmp_path / "r.json"),
            "--figure",
            str(tmp_path / "f.png"),
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "validation MAE" in out.stdout
    r = json.loads((tmp_path / "r.json").read_text())
    assert r["fits"]["output"]["alpha"] == pytest.approx(TRUE.alpha, rel=1e-3)
    assert r["fits"]["output"]["mae_C"] < 0.01  # CSV rounding only
    assert (tmp_path / "f.png").stat().st_size > 10_000


# ---------------------------------------------------------------------------------------------
# Metrics


def test_tracking_error_is_over_all_joints_and_valid_steps():
    err = np.zeros((4, 2, 3))
    err[:, 0] = np.radians([1.0, 2.0, 3.0])
    err[:, 1] = np.radians(10.0)
    valid = np.ones((4, 2), bool)
    valid[:, 1] = False  # a fallen world's steps do not count
    s = metrics.tracking_error_stats(err, valid)
    assert s["mean_deg"] == pytest.approx(2.0)
    assert s["std_deg"] == pytest.approx(np.std([1, 2, 3]))
    assert s["per_joint_deg"] == pytest.approx([1, 2, 3])


def test_window_mean_cancels_a_periodic_sway():
    t = np.arange(360) * 0.02
    v = (0.2 + 0.1 * np.sin(2 * np.pi * t / 0.72))[:, None, None]  # 36 steps per cycle
    m, ok = metrics.window_mean(v, np.ones((360, 1), bool), 36)
    np.testing.assert_allclose(m[ok], 0.2, atol=1e-9)
    valid = np.ones((360, 1), bool)
    valid[100] = False
    _, ok = metrics.window_mean(v, valid, 36)
    assert not ok[65:101].any() and ok[:65].all() and ok[101:].all()


def test_a_reset_after_a_fall_is_not_counted_as_a_push():
    # time left of the push per step in one world: a push (0.1 s), expiry (below zero), a fall
    # and its reset (back to 0), a second push
    left = np.array([-1.0, 0.1, 0.08, 0.06, -0.5, -0.52, 0.0, -0.02, 0.1, 0.08])
    before = np.concatenate([[-1.02], left[:-1]])
    assert np.nonzero(metrics.push_starts(left, before))[0].tolist() == [1, 8]


def test_push_survival_and_touchdowns():
    push = np.zeros((100, 2), bool)
    fell = np.zeros((100, 2), bool)
    push[10, 0] = push[50, 0] = push[20, 1] = push[95, 1] = True
    fell[55, 0] = True  # 5 steps after the second push of world 0
    s = metrics.push_survival(push, fell, window=10)
    assert (s["pushes"], s["survived"]) == (3, 2)  # the push at 95 is too late to judge
    contact = np.zeros((6, 1, 2), bool)
    contact[3:, 0, 0] = True
    t, n, f = metrics.touchdowns(contact, np.ones((6, 1), bool))
    assert (t.tolist(), f.tolist()) == ([3], [0])


def test_a_fall_is_charged_to_the_command_before_its_reset_redrew_it():
    command = np.zeros((5, 2, 1))
    command[:, 1, 0] = [0.1, 0.2, 0.3, -0.9, -0.9]  # world 1 falls at step 3 and is redrawn
    fell = np.zeros((5, 2), bool)
    fell[3, 1] = True
    fell[0, 0] = True  # world 0 falls in the first step: the command it started with
    before = np.array([[0.5], [0.0]])
    assert metrics.commands_at_falls(fell, command, before).tolist() == [[0.5], [0.3]]


def test_the_reward_quantity_level_is_ten_log_of_power():
    rng = np.random.default_rng(0)
    dv = rng.uniform(0, 0.1, size=(50, 3, 2))
    contact = np.ones((50, 3, 2), bool)
    valid = np.ones((50, 3), bool)
    a = metrics.reward_acceleration_level_db(dv, contact, valid, 0.02, 12)
    b = metrics.reward_acceleration_level_db(10 * dv, contact, valid, 0.02, 12)
    assert b - a == pytest.approx(10.0)
    contact[:, :, 1] = False  # swing (no contact) does not count
    c = metrics.reward_acceleration_level_db(dv, contact, valid, 0.02, 12)
    assert c < a


def test_halving_every_touchdown_speed_lowers_the_footfall_level_by_6_db():
    """The velocity model: a footfall's energy goes with its impact speed squared; only the
    speed just before each touchdown counts, not what the foot does in contact or in swing."""
    steps, worlds = 100, 2
    contact = np.zeros((steps, worlds, 2), bool)
    for start in range(10, steps, 25):  # a touchdown every 0.5 s, each foot
        contact[start : start + 12, :, 0] = True
        contact[start + 12 : start + 24, :, 1] = True
    valid = np.ones((steps, worlds), bool)
    rng = np.random.default_rng(1)
    vz = -rng.uniform(0.2, 0.6, size=(steps, worlds, 2))
    loud = metrics.footfall_sound_level_db(vz, contact, valid, 0.02)
    quiet = metrics.footfall_sound_level_db(0.5 * vz, contact, valid, 0.02)
    assert loud - quiet == pytest.approx(20 * np.log10(2))
    in_contact = vz.copy()
    in_contact[contact] *= 10.0  # speeds while touching: not the impact
    assert metrics.footfall_sound_level_db(in_contact, contact, valid, 0.02) == pytest.approx(loud)


def test_phase_profile_and_swing_window():
    phase = ((np.arange(72) + 0.5) / 36.0)[:, None] % 1.0  # two cycles, bin centres
    x = np.sin(2 * np.pi * phase)
    centres, mean, std = metrics.phase_profile(phase, x, np.ones_like(x, bool), 36)
    np.testing.assert_allclose(mean, np.sin(2 * np.pi * centres), atol=1e-9)
    np.testing.assert_allclose(std, 0.0, atol=1e-6)
    contact = np.ones(36)
    contact[30:] = 0.0
    contact[:2] = 0.0  # swing wraps around the cycle end
    np.testing.assert_array_equal(
        metrics.swing_window(contact, 1), [29, 30, 31, 32, 33, 34, 35, 0, 1, 2]
    )


def test_sole_pitch_sign_heel_up_is_positive():
    ang = 0.3  # rotation about +y by ang tips the sole's x axis (toe) down: heel up
    q = torch.tensor([math.cos(ang / 2), 0.0, math.sin(ang / 2), 0.0])
    assert float(metrics.sole_pitch_from_quat(q)) == pytest.approx(ang)


# ---------------------------------------------------------------------------------------------
# End to end on tiny policies (trained here for one iteration: a smoke test, not a result)

TINY = [
    "runner.max_iterations=1",
    "runner.num_steps_per_env=8",
    "sim.num_envs_cpu=2",
    "actor.hidden_dims=[32,32]",
    "critic.hidden_dims=[32,32]",
    "seed=0",
]
# The flat-foot reference cannot reach vx = 0.4 (IK out of reach at the grid corner): the
# ablation is trained over a smaller forward range.
FLAT = [
    "reference.walk.heel_toe=false",
    "reference.walk.vx=[-0.2,-0.1,0.0,0.1,0.25]",
    "commands.ranges.vx=[-0.2,0.25]",
]
VARIANTS = {
    "stand": ["task=olaf_stand"],
    "stand_no_thermal": ["task=olaf_stand", "rewards.neck_temperature.weight=0"],
    "walk": ["task=olaf_walk"],
    "walk_no_impact": ["task=olaf_walk", "rewards.impact_reduction.weight=0"],
    "walk_flat": ["task=olaf_walk", *FLAT],
}


@pytest.fixture(scope="session")
def tiny(tmp_path_factory):
    """{variant: checkpoint} of one-iteration policies with 32x32 networks."""
    from olaf.rl.train import main

    root = tmp_path_factory.mktemp("eval_runs")
    out = {}
    for name, extra in VARIANTS.items():
        assert main([*extra, *TINY, f"log_root={root}", f"run_name={name}"]) == 0
        (ckpt,) = root.glob(f"*/*_{name}/model_1.pt")
        out[name] = ckpt
    return out


def run_eval(*argv):
    from olaf.eval.__main__ import main

    return main([str(a) for a in argv])


def outputs(tmp_path, name):
    return ["--json", tmp_path / f"{name}.json", "--figure", tmp_path / f"{name}.png"]


def check_outputs(tmp_path, name):
    data = json.loads((tmp_path / f"{name}.json").read_text())
    assert (tmp_path / f"{name}.png").stat().st_size > 10_000
    return data


def test_eval_setting_is_the_nominal_robot_without_pushes():
    from olaf.eval.common import eval_task
    from olaf.tasks import load_task

    cfg = eval_task(load_task("olaf_stand"), seconds=300.0, neck_T0=61.0)
    ev = cfg.events
    assert not any(
        ev[n].enabled
        for n in (
            "randomize_friction",
            "randomize_masses",
            "randomize_actuators",
            "randomize_thermal",
        )
    )
    assert not ev["push_torso"].enabled and not ev["disturbance_forces"].enabled
    assert ev["initial_temperatures"].params["neck"] == [61.0, 61.0]
    assert cfg.episode_length_s > 300.0  # no time-out inside the run
    pushed = eval_task(load_task("olaf_stand"), 60.0, pushes=True, push_interval_s=(2.0, 3.0))
    assert pushed.events["push_torso"].enabled and pushed.events["push_torso"].interval_s == (2, 3)


def test_a_gpu_run_trained_with_the_recorded_step_evaluates_on_the_cpu():
    # sim.cuda_graph is a CUDA speed switch stored with a GPU run, not part of the task
    from olaf.config import ConfigError
    from olaf.env import OlafEnv
    from olaf.eval.common import eval_task
    from olaf.tasks import load_task

    gpu_run = load_task("olaf_stand", ["sim.cuda_graph=true", "sim.reset_by_mask=true"])
    assert not eval_task(gpu_run, 10.0, device="cpu").sim.cuda_graph
    assert eval_task(gpu_run, 10.0, device="cuda:0").sim.cuda_graph
    with pytest.raises(ConfigError, match="needs a CUDA device"):  # asked for here: refused
        OlafEnv(gpu_run, num_envs=1, device="cpu")


def test_tracking_runs_end_to_end(tiny, tmp_path, capsys):
    r = run_eval(
        "tracking",
        tiny["stand"],
        tiny["walk"],
        "--minutes",
        0.05,
        "--worlds",
        2,
        "--push-minutes",
        0.05,
        "--push-interval",
        0.5,
        1.0,
        "--push-window-s",
        0.5,
        *outputs(tmp_path, "tr"),
    )
    text = capsys.readouterr().out
    assert "Tracking: mean ± std" in text and "3.87 ± 2.40" in text and "4.02 ± 2.01" in text
    data = check_outputs(tmp_path, "tr")
    stand, walk = data["runs"]
    assert (stand["kind"], walk["kind"]) == ("stand", "walk")
    for run in (stand, walk):
        assert math.isfinite(run["tracking"]["mean_deg"]) and run["tracking"]["mean_deg"] > 0
        assert run["pushes"]["pushes"] >= 2  # a push every 0.5-1 s over 3 s per world
        assert len(run["tracking"]["per_joint_deg"]) == 15
    assert "velocity" in walk and "velocity" not in stand
    for run in (stand, walk):  # the tiny policies fall: each fall is charged to a command
        fc = run["fall_commands"]
        assert len(fc["values"]) == run["falls"] > 0
        assert all(len(g) == len(fc["names"]) for g in fc["values"])
    assert f"falls of {walk['policy']['label']}" in text
    assert r["runs"][0]["minutes_per_world"] == pytest.approx(0.05)


def test_thermal_reward_runs_end_to_end_and_tells_the_policies_apart(tiny, tmp_path, capsys):
    # Given in the wrong order: the configs say which one lacks the thermal reward.
    r = run_eval(
        "thermal-reward",
        tiny["stand"],
        tiny["stand_no_thermal"],
        "--seconds",
        3,
        "--minutes",
        0.1,
        "--worlds",
        1,
        "--T0",
        70,
        *outputs(tmp_path, "th"),
    )
    assert "Long run, final minute" in capsys.readouterr().out
    data = check_outputs(tmp_path, "th")
    assert data["policies"]["baseline"]["neck_temperature_weight"] == 0.0
    assert data["policies"]["thermal"]["neck_temperature_weight"] == 2.0
    assert r["baseline"]["T_start_C"] == pytest.approx(70.0, abs=3.0)  # after one step
    assert r["long"]["minutes"] == pytest.approx(0.1)


def test_thermal_reward_with_one_policy_runs_the_long_protocol_alone(tiny, tmp_path, capsys):
    """Two settings of a thermal policy compare on the long run without a baseline; a policy
    trained without the reward is refused for it."""
    r = run_eval(
        "thermal-reward", tiny["stand"], "--minutes", 0.05, "--worlds", 1, *outputs(tmp_path, "th1")
    )
    assert "Long run, final minute" in capsys.readouterr().out
    assert set(check_outputs(tmp_path, "th1")["policies"]) == {"thermal"}
    assert r["long"]["minutes"] == pytest.approx(0.05) and "baseline" not in r
    with pytest.raises(ValueError, match="without the thermal reward"):
        run_eval("thermal-reward", tiny["stand_no_thermal"], "--minutes", 0.05)
    # a walking policy is not a standing baseline (nor a thermal policy)
    with pytest.raises(ValueError, match="is a walk policy; this experiment stands"):
        run_eval("thermal-reward", tiny["walk"], tiny["stand"], "--minutes", 0.05)


def test_impact_runs_end_to_end(tiny, tmp_path):
    r = run_eval(
        "impact",
        tiny["walk_no_impact"],
        tiny["walk"],
        "--seconds",
        4,
        "--worlds",
        2,
        *outputs(tmp_path, "im"),
        "rewards.impact_reduction.params.a_max=0.5",  # far below any touchdown's acceleration
    )
    check_outputs(tmp_path, "im")
    assert r["policies"]["baseline"]["impact_reduction_weight"] == 0.0
    for k in ("baseline", "impact"):
        assert math.isfinite(r[k]["sound_level_dB"]) and math.isfinite(r[k]["reward_level_dB"])
        # both arms saturate at the reward's a_max, the ablation too (its reward never set it)
        assert r[k]["a_max_m_s2"] == 0.5
        assert r[k]["reward_level_saturated_dB"] < r[k]["reward_level_dB"] - 1.0
    # one reference for both arms: the heel-toe walk's swing apex at 0.2 m/s, some centimetres
    ref_apex = r["impact"]["reference_peak_swing_height_m"]
    assert r["baseline"]["reference_peak_swing_height_m"] == pytest.approx(ref_apex)
    assert 0.03 < ref_apex < 0.15
    assert r["sound_drop_dB"] == pytest.approx(
        r["baseline"]["sound_level_dB"] - r["impact"]["sound_level_dB"]
    )


def test_heel_toe_runs_end_to_end(tiny, tmp_path):
    r = run_eval(
        "heel-toe",
        tiny["walk"],
        tiny["walk_flat"],
        "--seconds",
        4,
        "--worlds",
        2,
        *outputs(tmp_path, "ht"),
    )
    check_outputs(tmp_path, "ht")
    assert r["policies"]["flat"]["heel_toe_reference"] is False
    # The references differ as designed: the heel-toe one rolls the feet, the flat one not.
    lo, hi = r["heel_toe"]["left"]["ref_pitch_range_deg"]
    assert lo < -10 and hi > 10
    lo, hi = r["flat"]["left"]["ref_pitch_range_deg"]
    assert abs(lo) < 1 and abs(hi) < 1


def test_exported_torchscript_policy_acts_like_its_checkpoint(tiny, tmp_path):
    from olaf.eval.common import Policy
    from olaf.rl.export import export_policy

    ckpt = Policy(tiny["stand"])
    env = ckpt.make_env(2, seconds=10.0)
    files = export_policy(ckpt.actor.cpu(), ckpt.infos, tmp_path / "exported")
    scripted = Policy(files["torchscript"])
    scripted._bind(env)
    with torch.inference_mode():
        np.testing.assert_allclose(scripted.act(env.obs), ckpt.act(env.obs), atol=1e-5)


def test_a_fall_does_not_cool_the_motors(tiny):
    """After a fall the world restarts on the reference, its actuators as hot as they were."""
    from olaf.eval.common import Policy, Recorder, rollout

    policy = Policy(tiny["stand"])
    env = policy.make_env(2, seconds=5.0, neck_T0=45.0)
    env.sim.views.temperature[:] = 90.0  # hot motors; the reset event would restart them at 45
    rec = Recorder()
    rollout(
        env, policy, 200, None, lambda e, term, trunc: rec.add(T=e.state.temperature, fell=term)
    )
    a = rec.arrays()
    assert a["fell"].any()  # one-iteration policies fall within seconds
    assert a["T"].min() > 80.0

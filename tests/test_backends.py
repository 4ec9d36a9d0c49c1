"""The two physics backends simulate the same task: C MuJoCo (``sim.backend=mujoco``, the actuator
pipeline as MuJoCo actuator dynamics) follows MuJoCo-Warp (``sim.backend=warp``, the pipeline's
kernel in the substep loop) from the same start through the same actions, to float32 precision,
and the reward terms agree."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from olaf.config import ConfigError
from olaf.env import OlafEnv
from olaf.sim import Simulator
from olaf.sim.backends import resolve_backend
from olaf.sim.mujoco_sim import MujocoSimulator
from olaf.sim.native import hold_controls
from olaf.tasks import load_task

SECONDS = 1.0


def _actions(t: int, n: int, dim: int, amplitude: float, rate: float) -> torch.Tensor:
    phase = torch.arange(dim)[None] * 0.7 + torch.arange(n)[:, None]
    return amplitude * torch.sin(rate * t + phase)


@pytest.fixture(scope="module")
def pair(robot):
    """One simulator of each backend, 3 worlds."""
    return Simulator(robot, 3, device="cpu"), MujocoSimulator(robot, 3, threads=2)


def _rollout(sim, steps: int, amplitude: float) -> dict[str, torch.Tensor]:
    sim.reset(None)
    q0 = sim.views.q_target.clone()
    rows: dict[str, list] = {k: [] for k in ("qpos", "qvel", "temperature", "tau2", "dvz2", "feet")}
    for t in range(steps):
        sim.step(q0 + _actions(t, sim.num_worlds, q0.shape[1], amplitude, 0.4))
        v, a = sim.views, sim.accum
        rows["qpos"].append(v.qpos.clone())
        rows["qvel"].append(v.qvel.clone())
        rows["temperature"].append(v.temperature.clone())
        rows["tau2"].append(a.torque_sq_mean.clone())
        rows["dvz2"].append(a.foot_dvz_sq_clipped.clone())
        rows["feet"].append(torch.cat((a.foot_contact.float(), a.foot_vz), 1))
    return {k: torch.stack(v) for k, v in rows.items()}


@pytest.mark.parametrize("amplitude, seconds", [(0.15, SECONDS), (1.5, 0.5)])
def test_both_backends_follow_the_same_trajectory(pair, amplitude, seconds):
    """PD holding the stand pose with small target motions (0.15 rad) for a second, and large
    ones (1.5 rad) where the torque-speed derating binds at every step and C MuJoCo re-runs the
    substeps one at a time. The large swings flail the legs at up to 14 rad/s; there float32
    (Warp) against float64 (C) rounding grows from 1e-6 rad to about 3e-2 rad between 0.5 and 1 s
    (it stays near 3e-5 with the derating off): chaos, not a different model, so that case is
    held to the tolerance over its first half second."""
    warp, native = pair
    steps = round(seconds / warp.dt)
    before = native.derated_reruns
    a, b = _rollout(warp, steps, amplitude), _rollout(native, steps, amplitude)
    assert not warp.views.diverged.any() and not native.views.diverged.any()
    torch.testing.assert_close(b["qpos"], a["qpos"], atol=1e-3, rtol=0)
    torch.testing.assert_close(b["qvel"], a["qvel"], atol=5e-2, rtol=1e-3)
    torch.testing.assert_close(b["temperature"], a["temperature"], atol=1e-3, rtol=0)
    torch.testing.assert_close(b["tau2"], a["tau2"], atol=1e-2, rtol=1e-3)
    torch.testing.assert_close(b["dvz2"], a["dvz2"], atol=1e-4, rtol=1e-2)
    torch.testing.assert_close(b["feet"], a["feet"], atol=1e-3, rtol=0)
    if amplitude > 1:
        assert native.derated_reruns > before  # the exact path ran, and still agrees


def test_the_derated_rerun_is_needed_where_the_derating_binds(robot):
    """Without the re-run (forcerange +-tau_max throughout), large targets leave the Warp
    backend's trajectory: the check catches a real difference, not a formality."""
    warp, native = Simulator(robot, 2, device="cpu"), MujocoSimulator(robot, 2, threads=1)
    native._exact_substeps = lambda worlds, start: None  # the mutation: derating ignored
    steps = round(0.5 / warp.dt)  # the window the exact path agrees within 1e-3 rad
    a, b = _rollout(warp, steps, 1.5), _rollout(native, steps, 1.5)
    assert (b["qpos"] - a["qpos"]).abs().max() > 1e-2


@pytest.mark.parametrize("task", ["olaf_stand", "olaf_walk"])
def test_the_tasks_reward_terms_agree_across_backends(robot, task):
    """The whole environment on either backend, same seed and actions for a second: the same
    observations, every reward term and the same terminations."""
    out = {}
    for backend in ("warp", "mujoco"):
        cfg = load_task(task, [f"sim.backend={backend}", "sim.seed=3", "sim.threads=2"])
        env = OlafEnv(cfg, num_envs=3, device="cpu", robot=robot)
        rows = []
        for t in range(round(SECONDS / env.dt)):
            action = _actions(t, 3, env.num_actions, 0.3, 0.3)
            obs, reward, terminated, truncated, _ = env.step(action)
            flags = torch.stack((terminated, truncated), 1).float()
            terms = env.rewards.last_terms
            rows.append(torch.cat((obs["critic"], terms, reward[:, None], flags), 1))
        out[backend] = torch.stack(rows)
    a, b = out["warp"], out["mujoco"]
    # each column against its own scale (joint accelerations are ~1e4, rewards ~1e-1); the
    # finite-difference terms (joint acceleration, foot velocity changes) amplify float32
    # differences of the state by 1 / dt
    scale = a.abs().amax(dim=(0, 1)).clamp(min=1.0)
    relative = (b - a).abs().amax(dim=(0, 1)) / scale
    assert relative.max() < 5e-3, f"column {int(relative.argmax())}: {float(relative.max()):.2e}"
    assert relative.median() < 1e-5


def test_hold_controls_ramp_from_the_previous_to_the_new_target():
    prev, new = np.zeros((1, 2)), np.array([[1.2, -2.4]])
    ramp = hold_controls(prev, new, 12)
    assert ramp.shape == (1, 12, 2)
    np.testing.assert_allclose(ramp[0, 0], new[0] / 12)
    np.testing.assert_allclose(ramp[0, -1], new[0])


def test_auto_picks_warp_on_cuda_and_c_mujoco_on_the_cpu():
    assert resolve_backend("auto", "cuda:0") == "warp"
    assert resolve_backend("auto", "cpu") == "mujoco"
    assert resolve_backend("warp", "cpu") == "warp"
    with pytest.raises(ValueError, match="runs on the CPU"):
        resolve_backend("mujoco", "cuda:0")


def test_a_bad_thread_count_is_one_clear_line():
    with pytest.raises(ConfigError, match="sim.threads=0: expected at least 1"):
        load_task("olaf_stand", ["sim.backend=mujoco", "sim.threads=0"])


def test_the_runtimes_backbone_clips_to_the_derated_band_when_a_joint_runs_fast(robot):
    """NativeActuators (the runtime's backbone, stepped from Python): a knee moving at 15 rad/s
    (between vel_derate 7.4 and vel_max 20) driven hard the same way gets the pipeline's derated
    torque, tau_max (20 - 15) / (20 - 7.4), not tau_max; driven against its motion (braking) it
    keeps tau_max; the band is lifted once the joint is slow again."""
    import mujoco

    from olaf.actuators import pipeline_params
    from olaf.sim.native import NativeActuators

    act = NativeActuators(robot)
    m, d = act.model, mujoco.MjData(act.model)
    mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
    mujoco.mj_forward(m, d)
    p = pipeline_params(robot)
    knee = robot.groups["backbone"].index("left_knee")
    dof = robot.dof_ids("backbone")[knee]
    q = d.qpos[robot.qpos_ids("backbone")].copy()
    tau_max, derate, vmax = (p[k][knee] for k in ("tau_max", "vel_derate", "vel_max"))

    def applied(qd: float, push: float, reset: bool = True) -> float:
        if reset:
            act.reset(d, target=q)
        d.qvel[:] = 0.0
        d.qvel[dof] = qd
        target = q.copy()
        target[knee] += push
        act.set_targets(target)  # substep 0 holds 1/12 of the push, low-passed: still huge
        act.before_substep(0, d)
        mujoco.mj_step(m, d)
        act.after_substep(0, d)
        return float(d.actuator_force[act.layout.backbone_actuators[knee]])

    expected = tau_max * (vmax - 15.0) / (vmax - derate)
    assert applied(15.0, 60.0) == pytest.approx(expected, rel=1e-4)
    assert expected < 0.5 * tau_max
    assert applied(15.0, -60.0) == pytest.approx(-tau_max, rel=1e-6)  # braking
    applied(15.0, 60.0)
    # slow again, no reset in between: the band is lifted, the full limit is back
    assert applied(0.0, 60.0, reset=False) == pytest.approx(tau_max, rel=1e-6)


def test_the_runtimes_backbone_steps_as_the_c_backend_does(robot):
    """NativeActuators (one MjData stepped from Python, the band set before a substep) and
    MujocoSimulator (one rollout call, a derated world re-run afterwards) give the same
    trajectory, torques and temperatures under 1.5 rad target swings, where the derating binds
    at every step: the same semantics by two schedules."""
    import mujoco

    from olaf.sim.native import NativeActuators

    sim = MujocoSimulator(robot, 1, threads=1)
    act = NativeActuators(robot)
    m, d = act.model, mujoco.MjData(act.model)
    sim.reset(None)
    v = sim.views
    d.qpos[:] = v.qpos[0].double().numpy()
    d.qvel[:] = v.qvel[0].double().numpy()
    mujoco.mj_forward(m, d)
    q0 = robot.default_joint_pos("backbone")
    act.reset(d, target=v.q_target[0].double().numpy())
    before = sim.derated_reruns
    for t in range(25):
        a = _actions(t, 1, len(q0), 1.5, 0.5)[0].numpy()
        target = (q0 + a).astype(np.float32)
        sim.advance(torch.as_tensor(target)[None])
        act.step(d, target)
        np.testing.assert_allclose(d.qpos, v.qpos[0].double().numpy(), atol=1e-5)
        np.testing.assert_allclose(act.torque[0].numpy(), sim.accum.torque[0].numpy(), atol=1e-3)
        np.testing.assert_allclose(act.temperature[0].numpy(), v.temperature[0].numpy(), atol=1e-4)
    assert sim.derated_reruns > before  # the band did bind


def test_a_derated_rerun_from_the_first_substep_out_of_band_equals_one_from_the_start(robot):
    """The substeps before a world's first one out of the derated band were inside it, so
    re-running from there gives what re-running the whole policy step gives."""
    sim = MujocoSimulator(robot, 3, threads=1)
    sim.reset(None)
    q0 = torch.as_tensor(robot.default_joint_pos("backbone"), dtype=torch.float32)
    exact = sim._exact_substeps
    starts = []

    def from_first(worlds, first):
        starts.append(first.copy())
        exact(worlds, first)

    def from_zero(worlds, first):
        exact(worlds, np.zeros_like(first))

    runs = {}
    for t in range(8):
        saved = sim.save_state()
        for name, rerun in (("zero", from_zero), ("first", from_first)):
            sim.load_state(saved)
            sim._exact_substeps = rerun
            sim.advance(q0 + _actions(t, 3, len(q0), 1.5, 0.5))
            runs[name] = copy.deepcopy(sim.save_state())
        for a, b in zip(runs["first"], runs["zero"], strict=True):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), atol=1e-5, rtol=0)
    sim._exact_substeps = exact
    assert any((s > 0).any() for s in starts)  # some re-runs did start later than substep 0

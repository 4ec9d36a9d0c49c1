"""The two tasks end to end on Warp's CPU device: shapes, resets, time-outs, randomization."""

import dataclasses
import math

import pytest
import torch

from olaf.config import ConfigError
from olaf.env import OlafEnv
from olaf.kinds import task_kind
from olaf.tasks import ResetCfg, load_task
from olaf.terms import rewards as R

NUM = 4


@pytest.fixture(scope="module", params=["olaf_stand", "olaf_walk"])
def env(request):
    cfg = load_task(request.param, ["episode_length_s=1.0"])  # time-outs within the test
    cfg = dataclasses.replace(
        cfg, reset=ResetCfg(0.0, 0.0, 0.0)
    )  # exact starts, unless a test adds noise
    return OlafEnv(cfg, num_envs=NUM, device="cpu")


def make_diverge(sim, world: int) -> None:
    """A NaN joint speed in one world's live physics state, whichever backend holds it (C
    MuJoCo's views are copies of its float64 state)."""
    if sim.backend == "mujoco":
        sim._state[world, sim._qvel_cols.start + 7] = float("nan")
    else:
        sim.views.qvel[world, 7] = float("nan")


def test_observation_groups_have_the_papers_state(env):
    dims = env.observation_dims()
    # p^P 3, theta^P 4, v^R 3, omega^R 3, q 15, qd 15, a_{t-1}, a_{t-2} 30, neck T 3, then g_t
    # (standing: neck 3 + torso rpy 3 + height 1; walking: neck 3 + path velocity 3, + phase 2).
    expected = 76 + (7 if env.kind == "stand" else 6 + 2)
    assert dims["policy"] == expected
    assert dims["critic"] > dims["policy"]
    assert env.obs["policy"].shape == (NUM, expected)


def test_200_random_steps_without_nan_with_resets_and_separate_time_outs(env):
    torch.manual_seed(0)
    saw_time_out = saw_failure = saw_log = False
    # Half the worlds hold the default pose (they stand until the 1 s time-out), half get
    # unit-variance random actions (they fall).
    gain = torch.tensor([0.0, 0.0, 1.0, 1.0])[:, None]
    for _ in range(200):
        action = gain * torch.randn(NUM, env.num_actions)
        obs, rew, terminated, truncated, extras = env.step(action)
        assert torch.isfinite(obs["policy"]).all() and torch.isfinite(obs["critic"]).all()
        assert torch.isfinite(rew).all()
        assert not torch.any(terminated & truncated)
        assert torch.equal(extras["time_outs"], truncated)
        saw_time_out |= bool(truncated.any())
        saw_failure |= bool(terminated.any())
        saw_log |= any(k.startswith("Episode_Reward/") for k in extras["log"])
    assert saw_time_out  # 1 s episodes
    assert saw_failure  # random actions knock Olaf over
    assert saw_log  # per-term episode sums are reported when worlds reset


def test_reset_starts_on_the_reference(env):
    ids = torch.arange(NUM)
    env.reset_worlds(ids)
    assert env.tracking_error().max().item() < 1e-4
    err = env.state.torso_pos_p[:, :2] - env.ref.torso_pos[:, :2]
    assert err.abs().max().item() < 1e-4


def test_reset_noise_starts_near_not_on_the_reference(env):
    env.cfg = dataclasses.replace(env.cfg, reset=ResetCfg(0.03, 0.1, 0.05))
    try:
        env.reset_worlds(torch.arange(NUM))
        err = env.tracking_error()
        assert torch.all(err > 1e-3) and torch.all(err < 0.03)
    finally:
        env.cfg = dataclasses.replace(env.cfg, reset=ResetCfg(0.0, 0.0, 0.0))


def test_randomization_stays_in_range_and_differs_between_worlds(env):
    env.reset_worlds(torch.arange(NUM))
    mu = env.privileged.friction
    assert torch.all((mu >= 0.4) & (mu <= 1.2))
    assert mu.unique().numel() == NUM
    kp = env.sim.get_field("kp")
    kp0 = env.sim.field_default("kp")
    ratio = kp / kp0
    assert torch.all((ratio >= 0.9 - 1e-6) & (ratio <= 1.1 + 1e-6))
    assert not torch.allclose(kp[0], kp[1])
    # the neck starts hot or cold, spanning the clip range
    t_neck = env.state.temperature[:, env.index.neck]
    assert torch.all((t_neck >= 45.0) & (t_neck <= 88.0))


def test_a_reward_ablation_is_one_override():
    cfg = load_task("olaf_walk", ["rewards.impact_reduction.weight=0"])
    assert cfg.rewards["impact_reduction"].weight == 0.0
    with pytest.raises(ConfigError, match="did you mean: impact_reduction"):
        load_task("olaf_walk", ["rewards.impact_reductoin.weight=0"])


def test_rough_terrain_gives_the_critic_real_heights():
    cfg = load_task("olaf_stand", ["terrain.kind=rough", "terrain.roughness_m=0.03"])
    env = OlafEnv(cfg, num_envs=2, device="cpu")
    heights = env.terrain_height_samples()
    assert heights.shape == (2, 27)  # 3 x 3 samples under the torso and each foot
    # the torso stands ~0.4 m above uneven ground
    assert torch.all(heights < -0.3) and heights.std() > 1e-3
    for _ in range(25):
        env.step(torch.zeros(2, env.num_actions))
    assert torch.isfinite(env.obs["critic"]).all()
    # the feet rest on the heightfield MuJoCo collides with, where height_at says it is
    assert env.state.foot_height.abs().max().item() < 0.01


def test_a_diverged_world_ends_with_zero_reward_not_nan(env):
    env.reset_worlds(torch.arange(NUM))
    make_diverge(env.sim, 3)
    _, reward, terminated, _, _ = env.step(torch.zeros(NUM, env.num_actions))
    assert terminated[3] and reward[3] == 0.0
    assert torch.isfinite(reward).all() and torch.isfinite(env.rewards.episode_sums).all()


def test_after_a_reset_the_action_history_is_the_held_start_pose(env):
    env.reset_worlds(torch.arange(NUM))
    held = env.q_default + env.action_scale * env.actions.previous
    torch.testing.assert_close(held, env.sim.views.q_target, atol=1e-5, rtol=0)
    # so a policy that keeps holding the start pose pays no action-rate penalty
    env.actions.push(env.actions.current.clone())
    assert torch.all(R.action_rate(env, env.index.legs) == 0.0)


def test_commands_stay_in_range_and_are_resampled_when_their_hold_runs_out():
    from olaf.managers.command import CommandManager

    cfg = load_task("olaf_walk").commands
    m = CommandManager(cfg, task_kind("walk"), 64, "cpu")
    m.start(torch.arange(64), *m.draw(64))
    before = m.target.clone()
    m.time_left[:32] = 0.01  # due within the next step
    m.time_left[32:] = 100.0
    m.step(0.02)
    changed = (m.target != before).any(dim=1)
    assert changed[:32].all() and not changed[32:].any()
    assert torch.all(m.target >= m.low) and torch.all(m.target <= m.high)
    assert torch.all(m.command >= m.low) and torch.all(m.command <= m.high)
    lo, hi = cfg.resample_s
    assert torch.all((m.time_left[:32] >= lo) & (m.time_left[:32] <= hi))
    # scripted commands are g_t at once, held until told otherwise
    m.set(torch.arange(64), torch.zeros(64, m.dim))
    m.step(1e6)
    assert torch.all(m.command == 0)


def test_g_t_follows_a_resampled_command_with_the_smoothing_time_constant():
    """No jump in g_t: after t it has covered 1 - exp(-t / tau) of the way."""
    from olaf.managers.command import CommandManager

    cfg = load_task("olaf_stand").commands
    m = CommandManager(cfg, task_kind("stand"), 8, "cpu")
    start, goal = m.draw(8)[0], m.draw(8)[0]
    m.start(torch.arange(8), start, torch.full((8,), 100.0))
    m.target[:] = goal
    dt, tau = 0.02, cfg.smoothing_s
    steps = []
    k = round(tau / dt)  # about one time constant
    for _ in range(k):
        previous = m.command.clone()
        m.step(dt)
        steps.append((m.command - previous).abs().max().item())
    torch.testing.assert_close(
        m.command, goal + (start - goal) * math.exp(-k * dt / tau), atol=1e-5, rtol=0
    )
    assert max(steps) < 0.1 * (goal - start).abs().max().item() + 1e-6  # no step jumps far


def test_a_resampled_command_is_seen_by_the_policy_before_it_is_scored(env):
    """The step is scored against the reference of the command the policy acted on; a command
    resampled in it shows first in the observation, then in the next step's reference."""
    env.reset_worlds(torch.arange(NUM))
    env.commands.time_left[0] = 0.5 * env.dt  # world 0's hold runs out within this step
    env.commands.time_left[1:] = 100.0
    acted_on = env.commands.command.clone()
    env.step(torch.zeros(NUM, env.num_actions))
    neck = slice(12, 15)  # the reference neck is g_t's neck targets
    lo, hi = env.reference.neck_low, env.reference.neck_high
    torch.testing.assert_close(env.ref.joint_pos[:, neck], acted_on[:, 0:3].clamp(lo, hi))
    # world 0: a new target, and g_t one filter step toward it (no jump); the others held
    c = env.commands
    assert (c.target[0, 0:3] != acted_on[0, 0:3]).all()  # the neck targets (never zeroed)
    alpha = 1.0 - math.exp(-env.dt / env.cfg.commands.smoothing_s)
    torch.testing.assert_close(c.command[0], acted_on[0] + alpha * (c.target[0] - acted_on[0]))
    torch.testing.assert_close(c.command[1:], acted_on[1:])


def test_the_neck_reference_moves_with_g_t_at_its_rate(env):
    """While g_t moves toward a new command, the neck reference is g_t's neck targets and its
    velocity is their rate, so tracking the moving target is not penalized as motion."""
    env.reset_worlds(torch.arange(NUM))
    env.commands.time_left[:] = 0.5 * env.dt  # every hold runs out within this step
    env.step(torch.zeros(NUM, env.num_actions))
    g, rate = env.commands.command.clone(), env.commands.rate.clone()
    env.commands.time_left[:] = 100.0
    env.step(torch.zeros(NUM, env.num_actions))
    neck = slice(12, 15)
    lo, hi = env.reference.neck_low, env.reference.neck_high
    inside = (g[:, 0:3] >= lo) & (g[:, 0:3] <= hi)
    assert inside.any() and rate[:, 0:3].abs().max() > 0.1
    torch.testing.assert_close(env.ref.joint_pos[:, neck], g[:, 0:3].clamp(lo, hi))
    torch.testing.assert_close(env.ref.joint_vel[:, neck], torch.where(inside, rate[:, 0:3], 0.0))


def test_the_critic_is_told_of_a_push_for_exactly_the_steps_it_acts(env):
    from olaf.terms.observations import external_force

    env.reset_worlds(torch.arange(NUM))
    env.wrenches.disturbance.zero_()
    push = torch.tensor([120.0, 0.0, 0.0, 0.0, 0.0, 5.0])
    env.wrenches.push[0], env.wrenches.push_time_left[0] = push, 2.5 * env.dt  # three steps
    seen = []
    for _ in range(4):
        seen.append(external_force(env)[0].clone())
        env.step(torch.zeros(NUM, env.num_actions))
    for told in seen[:3]:
        torch.testing.assert_close(told, push / env.wrench_scale)
    assert not seen[3].any()


def test_inverse_weights_are_refreshed_every_inertia_constants_every_steps(env, monkeypatch):
    """Resets in the step recompute subtree masses only; the inverse weights follow on a fixed
    schedule (sim.inertia_constants_every) instead of at every reset, and an exact reset from
    outside the step starts the schedule again."""
    calls = []
    real = env.sim.update_constants
    monkeypatch.setattr(
        env.sim, "update_constants", lambda *a, **k: calls.append(k.get("inertia")) or real(*a, **k)
    )
    every = env.cfg.sim.inertia_constants_every
    assert every == 24
    env.reset_worlds(torch.arange(NUM))
    assert calls == [None] and env._steps_since_inertia == 0  # None: full (the sim's setting)
    torch.manual_seed(0)
    for _ in range(3 * every):
        env.step(torch.randn(NUM, env.num_actions))  # unit noise: worlds fall and reset
    resets, scheduled = calls.count(False), calls.count(None) - 1
    assert resets > 3  # resets happened, with subtree masses only
    assert 1 <= scheduled <= 3 < resets + scheduled  # at most one full update per 24 steps


def test_stale_inverse_weights_barely_change_a_standing_trajectory(robot):
    """Why the schedule is safe: with the largest mass, centre-of-mass and armature draws the
    randomization makes, 0.5 s of standing under PD with the default model's inverse weights
    (up to ~25% off) stays within 1 mm and 0.1 deg of the exact run (C MuJoCo)."""
    import copy

    import mujoco
    import numpy as np

    def stand(set_const: bool):
        m = copy.copy(robot.model)
        torso, head = robot.body_id("torso"), robot.body_id("head")
        m.body_mass[torso] += 1.0
        m.body_mass[head] *= 1.1
        m.body_ipos[torso] += 0.02
        m.dof_armature[:] *= 1.2
        d = mujoco.MjData(m)
        if set_const:
            mujoco.mj_setConst(m, d)
        mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
        p, q0 = robot.actuator_params("backbone"), robot.default_joint_pos("backbone")
        qi, vi = robot.qpos_ids("backbone"), robot.dof_ids("backbone")
        ai = robot.actuator_ids("backbone")
        d.ctrl[robot.actuator_ids("show")] = robot.default_joint_pos("show")
        out = []
        for _ in range(int(0.5 / m.opt.timestep)):
            tau = p["kp"] * (q0 - d.qpos[qi]) - p["kd"] * d.qvel[vi]
            d.ctrl[ai] = np.clip(tau, -p["tau_max"], p["tau_max"])
            mujoco.mj_step(m, d)
            out.append(d.qpos.copy())
        return np.array(out), m.body_invweight0.copy()

    exact, w_exact = stand(True)
    stale, w_stale = stand(False)
    assert np.max(np.abs(w_exact - w_stale) / (np.abs(w_exact) + 1e-9)) > 0.1  # really stale
    assert np.abs(exact[:, :3] - stale[:, :3]).max() < 1e-3
    assert np.degrees(np.abs(exact[:, 7:] - stale[:, 7:]).max()) < 0.1


def test_the_solver_limits_are_a_config_override_that_leaves_the_shared_model_alone():
    cfg = load_task("olaf_walk", ["sim.solver_iterations=4", "sim.solver_ls_iterations=8"])
    env = OlafEnv(cfg, num_envs=1, device="cpu")
    assert (env.sim.mj_model.opt.iterations, env.sim.mj_model.opt.ls_iterations) == (4, 8)
    assert env.robot.model.opt.iterations == 10  # the MJCF's, for every other simulator
    with pytest.raises(ConfigError, match="sim.solver_iterations=0"):
        load_task("olaf_walk", ["sim.solver_iterations=0"])


def test_policy_observation_is_the_critics_plus_bounded_noise_then_scaled_and_clipped():
    """Each term: value + U(-noise, noise) (the actor's group only), times its scale, clipped:
    the actor's columns lie within noise x scale of the noiseless critic's, exactly on them
    where a term has no noise, and a clipped term stays within its bound."""
    cfg = load_task("olaf_walk", ["observations.critic.terms.joint_velocity.clip=0.05"])
    env = OlafEnv(cfg, num_envs=NUM, device="cpu")
    torch.manual_seed(0)
    for _ in range(5):
        env.step(0.3 * torch.randn(NUM, env.num_actions))

    def columns(group):
        out, start = {}, 0
        for name, n in env.observations.layout[group]:
            out[name] = env.obs[group][:, start : start + n]
            start += n
        return out

    actor, critic = columns("policy"), columns("critic")
    terms = cfg.observations["policy"].terms
    for name, x in actor.items():
        t = terms[name]
        if name == "joint_velocity":  # the critic's is clipped in this test
            scaled = env.state.qd * t.scale
            assert (x - scaled).abs().max() <= t.noise * t.scale + 1e-6
            assert 0 < (x - scaled).abs().max()
            continue
        diff = (x - critic[name]).abs().max()
        assert diff <= t.noise * t.scale + 1e-6, name
        if t.noise == 0.0:
            assert diff == 0.0, name
    assert critic["joint_velocity"].abs().max() <= 0.05
    assert critic["joint_velocity"].abs().max() == 0.05  # random actions swing past 0.5 rad/s


def _reward_per_step(env, actions_of, steps: int) -> tuple[float, int]:
    total, falls = 0.0, 0
    for _ in range(steps):
        _, reward, terminated, _, _ = env.step(actions_of(env))
        total += float(reward.mean())
        falls += int(terminated.sum())
    return total / steps, falls


def test_following_the_walking_reference_pays_more_than_standing_still():
    # The incentive to step at all: a robot that plays the walking reference into its PD (no
    # balance learned) must earn more per step than one holding the standing pose while the
    # path frame walks away, else PPO has no gradient toward stepping.
    from olaf.eval.common import eval_task

    fixed = dict(neck_pitch=0, neck_yaw=0, neck_roll=0, vx=0.3, vy=0, yaw_rate=0)
    overrides = [f"commands.ranges.{k}=[{v},{v}]" for k, v in fixed.items()]
    cfg = eval_task(load_task("olaf_walk", [*overrides, "commands.zero_probability=0.0"]), 10.0)
    per_step = {}
    for name, actions_of in {
        "reference": lambda e: e.reference_action(),
        "standing pose": lambda e: torch.zeros(e.num_envs, e.num_actions),
    }.items():
        env = OlafEnv(cfg, num_envs=8, device="cpu")
        per_step[name] = _reward_per_step(env, actions_of, 40)
    (ref, ref_falls), (still, _) = per_step["reference"], per_step["standing pose"]
    assert ref_falls <= 1, per_step
    assert ref > 1.2 * still, per_step


def test_the_first_observation_after_a_reset_shows_the_feet_the_start_stands_on(env):
    env.reset_worlds(torch.arange(NUM))
    assert torch.equal(env.state.foot_contact, env.ref.contact > 0.5)
    env.step(torch.zeros(NUM, env.num_actions))
    env.reset_worlds(torch.tensor([1]))  # by index, the other worlds keep their step's contacts
    assert torch.equal(env.state.foot_contact[1], env.ref.contact[1] > 0.5)


def test_after_a_reset_a_push_comes_within_its_interval_or_at_a_random_phase():
    """Pushes every 12-15 s (BDX). With the per-episode clock an episode shorter than 12 s never
    meets one; with ``reset_phase`` the first push after a reset lands anywhere in (0, 15) s."""
    from types import SimpleNamespace

    from olaf.managers.event import EventManager
    from olaf.tasks import EventTermCfg

    env = SimpleNamespace(num_envs=4096, device="cpu")
    first = {}
    for phase in (False, True):
        push = EventTermCfg(mode="interval", interval_s=(12.0, 15.0), reset_phase=phase)
        events = EventManager({"push_torso": push}, env)
        events.reset_clocks(torch.arange(env.num_envs))
        first[phase] = events._time_left[0]
    assert first[False].min() >= 12.0 and first[False].max() <= 15.0
    assert first[True].min() < 1.0 and first[True].max() > 14.0
    assert 0.35 < (first[True] < 6.0).float().mean() < 0.45  # uniform on (0, 15)


def test_the_thermal_cbf_sees_table_is_rate_at_the_clipped_temperature(env):
    """dT/dt for the reward comes from Table I's model (not a world's randomized plant) at the
    temperature clipped to 70-85 degC, with the step's mean tau^2: a neck hotter than the clip is
    charged as if at 85 degC, one cooler as if at 70."""
    env.reset_worlds(torch.arange(NUM))
    neck = env.index.neck
    alpha = env.sim.get_field("thermal_alpha")[:, neck]
    assert not torch.allclose(alpha[0], alpha[1])  # the worlds' plants do differ
    env.sim.views.temperature[:, neck] = torch.tensor([60.0, 75.0, 90.0, 100.0])[:, None]
    env.step(torch.zeros(NUM, env.num_actions))
    t = env.sim.views.temperature[:, neck].clamp(70.0, 85.0)
    tau_sq = env.sim.accum.torque_sq_mean[:, neck]
    expected = -0.038 * (t - 43.94) + 0.377 * tau_sq  # paper Table I
    torch.testing.assert_close(env.state.temperature_rate_clipped[:, neck], expected)
    torch.testing.assert_close(env.state.temperature_clipped[:, neck], t)


def test_actions_are_offsets_from_the_default_pose_scaled_per_group_and_clipped():
    """q_target = q_default + scale * clip(a, +-10), the neck with its own scale."""
    cfg = load_task("olaf_stand", ["actions.scale_neck=0.25", "actions.scale_legs=0.5"])
    env = OlafEnv(cfg, num_envs=2, device="cpu")
    env.reset_worlds(torch.arange(2))
    a = torch.full((2, env.num_actions), 0.1)
    a[1] = 20.0  # beyond the clip
    env.step(a)
    neck = torch.zeros(env.num_actions, dtype=torch.bool)
    neck[env.index.neck] = True
    scale = torch.where(neck, 0.25, 0.5)
    clipped = a.clamp(-cfg.actions.clip, cfg.actions.clip)
    expected = env.q_default + scale * clipped
    torch.testing.assert_close(env.sim.views.q_target, expected, atol=1e-6, rtol=0)
    assert neck.sum() == 3 and cfg.actions.clip == 10.0


def test_a_world_that_fails_on_its_time_out_step_is_terminated_not_truncated(env):
    """No bootstrap from a fall: failure wins over the time-out on the same step."""
    env.reset_worlds(torch.arange(NUM))
    env.episode_step[:] = env.max_episode_steps - 1  # every world's next step is its last
    make_diverge(env.sim, 1)  # world 1 diverges: a failure
    _, _, terminated, truncated, extras = env.step(torch.zeros(NUM, env.num_actions))
    assert terminated.tolist() == [False, True, False, False]
    assert truncated.tolist() == [True, False, True, True]
    assert torch.equal(extras["time_outs"], truncated)


def test_the_critic_sees_the_randomized_actuators_and_masses_as_written(env):
    """The privileged scales and offsets are what the randomization wrote into the simulator,
    in the order the critic's columns name them (kp, kd, tau_max; torso kg, head kg, com xyz)."""
    env.reset_worlds(torch.arange(NUM))
    p = env.privileged
    for k, name in enumerate(("kp", "kd", "tau_max")):
        ratio = env.sim.get_field(name) / env.sim.field_default(name)
        cols = p.actuator_scales[:, k * env.num_actions : (k + 1) * env.num_actions]
        torch.testing.assert_close(cols, ratio)
    torso, head = env.robot.body_id("torso"), env.robot.body_id("head")
    mass, mass0 = env.sim.get_field("body_mass"), env.sim.field_default("body_mass")
    torch.testing.assert_close(p.mass_com[:, 0], mass[:, torso] - mass0[torso])
    torch.testing.assert_close(p.mass_com[:, 1], mass[:, head] - mass0[head])
    ipos, ipos0 = env.sim.get_field("body_ipos"), env.sim.field_default("body_ipos")
    torch.testing.assert_close(p.mass_com[:, 2:], ipos[:, torso] - ipos0[torso])
    assert p.mass_com[:, 0].abs().max() > 0.05  # randomized, not the defaults


def critic_term(env, name: str) -> torch.Tensor:
    """One term's columns of the (noiseless) critic observation."""
    offset = 0
    for term, size in env.observations.layout["critic"]:
        if term == name:
            return env.obs["critic"][:, offset : offset + size]
        offset += size
    raise KeyError(name)


def test_the_state_holds_the_last_two_actions_newest_first_and_the_neck_temperature_in_unit_range(
    env,
):
    """s_t's (a_{t-1}, a_{t-2}) when choosing a_t, and T mapped from the 70-85 degC clip to
    [-1, 1]; the torso orientation is the quaternion with w >= 0 (q and -q are one rotation)."""
    env.reset_worlds(torch.arange(NUM))
    a1 = torch.full((NUM, env.num_actions), 0.01)
    a2 = torch.full((NUM, env.num_actions), -0.02)
    env.step(a1)
    env.sim.views.temperature[:, env.index.neck] = torch.tensor([60.0, 70.0, 77.5, 95.0])[:, None]
    env.step(a2)
    torch.testing.assert_close(critic_term(env, "previous_actions"), torch.cat((a2, a1), dim=1))
    # the observation reads the temperature after the step: compare with the clip of that one
    t = env.sim.views.temperature[:, env.index.neck].clamp(70.0, 85.0)
    torch.testing.assert_close(critic_term(env, "neck_temperature"), (t - 77.5) / 7.5)
    assert critic_term(env, "neck_temperature")[3].min() == 1.0  # hotter than the clip
    assert torch.all(critic_term(env, "torso_orientation_path")[:, 0] >= 0.0)


def test_a_push_is_a_horizontal_90_to_150_n_shove_for_a_tenth_of_a_second(env):
    from olaf.terms.events import push_torso

    ids = torch.arange(NUM)
    for _ in range(5):
        push_torso(env, ids)
        force, torque = env.wrenches.push[:, :3], env.wrenches.push[:, 3:]
        assert torch.all(force[:, 2] == 0.0)
        size = force[:, :2].norm(dim=1)
        assert torch.all((size >= 90.0 - 1e-3) & (size <= 150.0 + 1e-3))
        assert torch.all(torque.norm(dim=1) <= 15.0 + 1e-3)
        assert torch.allclose(env.wrenches.push_time_left, torch.tensor(0.1))
    env.reset_worlds(ids)


def test_walking_commands_stand_still_with_their_probability_and_keep_the_neck_moving():
    from olaf.kinds import Walk
    from olaf.managers.command import CommandManager

    VELOCITY = Walk.velocity

    cfg = load_task("olaf_walk").commands
    assert 0.0 < cfg.zero_probability < 0.5
    torch.manual_seed(0)
    g, _ = CommandManager(cfg, task_kind("walk"), 1, "cpu").draw(20000)
    still = (g[:, VELOCITY] == 0.0).all(dim=1)
    assert still.float().mean().item() == pytest.approx(cfg.zero_probability, abs=0.01)
    assert (g[:, VELOCITY] == 0.0).any(dim=1).sum() == still.sum()  # all three or none
    assert (g[still][:, :3] != 0.0).all()  # the neck targets are still drawn


def test_the_walking_task_saturates_each_substeps_foot_velocity_change_at_a_max():
    """The impact term's a_max reaches the simulator's accumulator as a_max * physics dt: the
    paper's saturation is applied where the velocity changes are summed, each substep."""
    from olaf.terms.rewards import IMPACT_A_MAX

    walk = OlafEnv(load_task("olaf_walk"), num_envs=1, device="cpu")
    a_max = walk.cfg.rewards["impact_reduction"].params.get("a_max", IMPACT_A_MAX)
    dv_max = walk.sim.impact_dv_max
    assert dv_max == pytest.approx(a_max * walk.sim.physics_dt)
    assert dv_max == pytest.approx(a_max / 600.0)


@pytest.mark.parametrize("key", ["sim.num_envs_cpu=0", "sim.num_envs_cpu=-4"])
def test_a_world_count_below_one_is_one_line_naming_the_setting(key):
    with pytest.raises(ConfigError, match=key.replace("-", "\\-") + ": expected at least 1"):
        load_task("olaf_stand", [key])
    with pytest.raises(ConfigError, match="num_envs.*=0: expected at least 1"):
        OlafEnv(load_task("olaf_stand"), num_envs=0, device="cpu")


@pytest.mark.parametrize("backend", ["mujoco", "warp"])
def test_a_non_finite_action_ends_its_world_as_diverged_and_no_nan_gets_in(backend):
    """A NaN from a diverging policy: that world ends (diverged, reward 0) holding its last
    action; the other world steps on; no NaN reaches the rewards or the observations."""
    env = OlafEnv(load_task("olaf_walk", [f"sim.backend={backend}"]), num_envs=2, device="cpu")
    a = torch.zeros(2, env.num_actions)
    a[0, 3] = float("nan")
    obs, reward, terminated, truncated, _ = env.step(a)
    assert terminated.tolist() == [True, False] and not truncated.any()
    assert reward[0] == 0.0 and torch.isfinite(reward).all()
    assert all(torch.isfinite(o).all() for o in obs.values())
    obs, reward, terminated, _, _ = env.step(torch.zeros(2, env.num_actions))
    assert not terminated.any() and torch.isfinite(reward).all()

"""``sim.compile``: the managers and observations compiled with torch.compile step exactly as
the eager code does, with a small fraction of the launches."""

from __future__ import annotations

import pytest
import torch

from olaf.env import OlafEnv
from olaf.tasks import load_task


def test_compiled_managers_step_like_the_eager_ones(robot):
    from olaf.profiling import launches_by_stage

    envs = {}
    for compiled in (False, True):
        cfg = load_task("olaf_walk", [f"sim.compile={str(compiled).lower()}", "sim.seed=3"])
        env = OlafEnv(cfg, num_envs=4, device="cpu", robot=robot)
        # hold the commands: the compiled graph draws its (unused) resamples from another stream
        env.commands.set(torch.arange(4), env.commands.command.clone())
        envs[compiled] = env
    g = torch.Generator().manual_seed(0)
    actions = [0.2 * torch.randn(4, envs[False].num_actions, generator=g) for _ in range(4)]
    out = {}
    for compiled, env in envs.items():
        rewards, critic = [], []
        for a in actions:
            obs, r, *_ = env.step(a)
            rewards.append(r.clone())
            critic.append(obs["critic"].clone())  # noise-free (the actor's noise draws differ)
        out[compiled] = torch.stack(rewards), torch.stack(critic)
    torch.testing.assert_close(out[True][0], out[False][0], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(out[True][1], out[False][1], atol=1e-5, rtol=1e-5)

    eager, fused = (sum(launches_by_stage(envs[c], 1).values()) for c in (False, True))
    assert fused < 0.3 * eager


def test_the_eager_step_times_each_manager_stage(robot):
    env = OlafEnv(load_task("olaf_stand"), num_envs=2, device="cpu", robot=robot)
    env.timer.enabled = True
    env.step(torch.zeros(2, env.num_actions))
    stages = set(env.timer.mean_ms())
    assert {"reference", "terminations_rewards", "physics"} <= stages
    assert "managers_compiled" not in stages


@pytest.fixture
def eager_random_stream():
    """Compiled code draws from eager's random stream (inductor's own differs), so that
    compiled and eager runs can be compared number for number. Set through inductor's own
    ``config.patch``: its config module refuses plain attribute patching, and a half-undone
    patch leaves torch's export machinery broken for the rest of the session."""
    import torch._inductor.config as inductor_cfg

    with inductor_cfg.patch(fallback_random=True):
        yield


def test_a_compiled_mask_reset_starts_the_worlds_where_the_eager_one_does(
    robot, eager_random_stream
):
    """sim.compile also compiles the reset's torch work before the simulator's reset
    (randomization, command, phase, path frame, reference, start state) on the mask path: the
    same start states with a fraction of the launches. Inductor's own random stream differs
    from eager's, so the comparison draws both from eager's (fallback_random)."""
    from olaf.profiling import launches_by_stage

    starts, launches = {}, {}
    for compiled in (False, True):
        overrides = [f"sim.compile={str(compiled).lower()}", "sim.reset_by_mask=true"]
        env = OlafEnv(load_task("olaf_walk", overrides), num_envs=4, device="cpu", robot=robot)
        rows = []
        for i in range(3):
            sel = torch.zeros(4, dtype=torch.bool)
            sel[i] = sel[3] = True
            torch.manual_seed(10 + i)
            env.reset_worlds(sel, inertia=False)
            rows.append(torch.cat((env.sim.views.qpos, env.state.q, env.ref.joint_pos), 1))
        starts[compiled] = torch.stack(rows)
        launches[compiled] = launches_by_stage(env, 1)["resets"]
    torch.testing.assert_close(starts[True], starts[False], atol=1e-5, rtol=1e-5)
    assert launches[True] < 0.6 * launches[False]


def test_compiled_steps_with_falls_and_time_outs_match_the_eager_ones(robot, eager_random_stream):
    """The whole mask-path step compiled (managers, observations, reset start) against eager,
    through worlds that fall and time out: the same rewards, flags and observations."""
    out = {}
    for compiled in (False, True):
        overrides = [
            f"sim.compile={str(compiled).lower()}",
            "sim.reset_by_mask=true",
            "episode_length_s=0.3",
        ]
        env = OlafEnv(load_task("olaf_walk", overrides), num_envs=4, device="cpu", robot=robot)
        torch.manual_seed(1)
        actions = torch.randn(30, 4, env.num_actions)
        rows, ended = [], 0
        for a in actions:
            obs, r, terminated, truncated, _ = env.step(a)
            ended += int((terminated | truncated).sum())
            flags = torch.stack((terminated, truncated), 1).float()
            rows.append(torch.cat((obs["policy"], obs["critic"], r[:, None], flags), 1))
        out[compiled] = torch.stack(rows), ended
    assert out[False][1] >= 8  # time-outs every 15 steps, and falls: resets really ran
    torch.testing.assert_close(out[True][0], out[False][0], atol=1e-4, rtol=1e-4)

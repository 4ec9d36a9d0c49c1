"""``sim.compile``: the managers and observations compiled with torch.compile step exactly as
the eager code does, with a small fraction of the launches."""

from __future__ import annotations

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

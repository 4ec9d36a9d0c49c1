"""Pretraining the actor on the animation reference (olaf.rl.pretrain)."""

from __future__ import annotations

import pytest
import torch

from olaf.config import load_yaml
from olaf.env import OlafEnv
from olaf.rl.checkpoint import load_checkpoint
from olaf.tasks import load_task

NUM = 8


@pytest.fixture(scope="module")
def runner(robot):
    from olaf.rl.runner import OlafRunner
    from olaf.rl.vecenv import OlafVecEnv
    from olaf.train_cfg import ModelCfg, RunnerCfg, TrainCfg

    env = OlafEnv(load_task("olaf_walk"), num_envs=NUM, device="cpu", robot=robot)
    small = ModelCfg(hidden_dims=(64, 64))
    train = TrainCfg(device="cpu", actor=small, critic=small, runner=RunnerCfg(num_steps_per_env=4))
    torch.manual_seed(0)
    return OlafRunner(OlafVecEnv(env), train, None, "cpu", {})


def policy_error_deg(runner, steps: int = 16) -> float:
    """RMS of the actor's PD targets against the reference's on the states it visits itself."""
    from olaf.rl.pretrain import collect

    env = runner.env.env
    actor = runner.alg.get_policy()
    obs, target, _ = collect(runner.env, actor, steps, expert=False, noise_std=0.0)
    with torch.no_grad():
        from tensordict import TensorDict

        mean = actor(TensorDict({"policy": obs}, batch_size=[obs.shape[0]]))
    return float(((mean - target) * env.action_scale).square().mean().sqrt().rad2deg())


def test_the_pretrained_actor_puts_its_pd_targets_on_the_reference(runner):
    """A random actor's targets are the default pose plus noise, far from the walk (15 deg
    RMS); after pretraining they follow the reference's within a few degrees, on states the
    actor visits itself (its falls included: 8 worlds give little data to generalise from)."""
    from olaf.rl.pretrain import pretrain_on_reference
    from olaf.train_cfg import PretrainCfg

    before = policy_error_deg(runner)
    cfg = PretrainCfg(
        enabled=True, rounds=3, steps_per_round=48, gradient_steps=300, batch_size=256
    )
    stats = pretrain_on_reference(runner, cfg, "olaf_walk", verbose=False)
    after = policy_error_deg(runner)
    assert stats.samples > 3 * NUM * 40  # the rounds' pairs, less those across a reset
    assert after < 0.4 * before and after < 6.0, (before, after)


def test_after_pretraining_every_world_begins_a_fresh_episode(runner):
    """PPO's first iteration logs its own episodes: restart zeroes the episode sums, the episode
    log and the step counters, and the observation shows the new starts in the same buffers."""
    env = runner.env.env
    for _ in range(3):
        env.step(torch.zeros(NUM, env.num_actions))
    buffers = {k: v.data_ptr() for k, v in env.obs.items()}
    obs = env.restart()
    assert (env.episode_step == 0).all()
    assert (env.rewards.episode_sums == 0).all()
    assert int(env.episode_log.filled) == 0
    assert {k: v.data_ptr() for k, v in obs.items()} == buffers
    # the critic's group is noise free: computed again, it reads the same
    torch.testing.assert_close(obs["critic"], env.observations.compute()["critic"])


def test_a_run_pretrains_when_asked_and_records_it(tmp_path):
    from conftest import run

    out = run(
        "train.py",
        "task=olaf_walk",
        "sim.num_envs_cpu=4",
        "runner.max_iterations=1",
        "actor.hidden_dims=[32]",
        "critic.hidden_dims=[32]",
        "pretrain.enabled=true",
        "pretrain.steps_per_round=4",
        "pretrain.gradient_steps=20",
        "pretrain.rounds=2",
        f"log_root={tmp_path}",
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "pretrained on the reference: 2 rounds" in out.stdout
    (ckpt,) = tmp_path.glob("olaf_walk/*/model_1.pt")
    _, data = load_checkpoint(ckpt)
    assert data["infos"]["pretrain"]["rounds"] == 2
    assert load_yaml(ckpt.parent / "config.yaml")["train"]["pretrain"]["enabled"] is True

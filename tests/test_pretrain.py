"""Pretraining the actor on the animation reference (olaf.rl.pretrain)."""

from __future__ import annotations

import math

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
    from olaf.rl.pretrain import collect, target_error

    actor = runner.alg.get_policy()
    obs, target, _ = collect(runner.env, actor, steps, expert=False, noise_std=0.0)
    return math.degrees(target_error(actor, obs, target, runner.env.env.action_scale))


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


class Recording:
    """The vec env as ``collect`` sees it, keeping what each step showed: the observation the
    actor acted on, the worlds that ended, and the reference action right after the step."""

    def __init__(self, vec_env):
        self.inner, self.env, self.steps = vec_env, vec_env.env, []

    def get_observations(self):
        self.obs = self.inner.get_observations()
        return self.obs

    def step(self, action):
        shown = self.obs["policy"].clone()
        self.obs, reward, done, extras = self.inner.step(action)
        self.steps.append((shown, done.clone(), self.env.reference_action().clone()))
        return self.obs, reward, done, extras


def test_each_observation_is_paired_with_the_next_steps_reference_and_resets_are_dropped(runner):
    """The target of what the actor saw at t is the reference action at t+1, the pose the
    first-order hold reaches at the end of the step; a world that reset in the step is left
    out (its reference after the step is its next episode's). World 0 times out at step 3."""
    from olaf.rl.pretrain import collect

    env = runner.env.env
    env.restart()
    env.episode_step[0] = env.max_episode_steps - 3
    rec = Recording(runner.env)
    obs, target, _ = collect(rec, runner.alg.get_policy(), 6, expert=True, noise_std=0.0)
    kept = [~done for _, done, _ in rec.steps]
    assert not kept[2][0] and all(k[0] for i, k in enumerate(kept) if i != 2)
    assert obs.shape[0] == sum(int(k.sum()) for k in kept) < 6 * NUM
    shown = [o[k] for (o, _, _), k in zip(rec.steps, kept, strict=True)]
    after = [a[k] for (_, _, a), k in zip(rec.steps, kept, strict=True)]
    torch.testing.assert_close(obs, torch.cat(shown))
    torch.testing.assert_close(target, torch.cat(after))
    # and the reference does move between the observation's step and the target's
    assert (rec.steps[1][2] - rec.steps[0][2]).abs().max() > 1e-3


def test_after_pretraining_every_world_begins_a_fresh_episode(runner):
    """PPO's first iteration logs its own episodes: restart zeroes the episode sums, the episode
    log and the step counters, and the observation shows the new starts; what the last step
    returned stays as it was."""
    env = runner.env.env
    env.episode_step[:] = env.max_episode_steps - 1  # every episode ends in the next step
    last, *_ = env.step(torch.zeros(NUM, env.num_actions))
    env.step(torch.zeros(NUM, env.num_actions))
    assert int(env.episode_log.filled) > 0 and (env.rewards.episode_sums != 0).any()
    kept = {k: v.clone() for k, v in last.items()}
    obs = env.restart()
    assert (env.episode_step == 0).all()
    assert (env.rewards.episode_sums == 0).all()
    assert int(env.episode_log.filled) == 0
    assert obs is env.obs
    for k in kept:
        torch.testing.assert_close(last[k], kept[k])
    # the critic's group is noise free: computed again, it reads the same
    torch.testing.assert_close(obs["critic"], env.observations.compute()["critic"])


@pytest.mark.parametrize(
    "override", ["pretrain.rounds=0", "pretrain.batch_size=0", "pretrain.learning_rate=0"]
)
def test_a_pretraining_setting_out_of_range_is_a_config_error(override):
    from olaf.config import ConfigError, apply_overrides
    from olaf.train_cfg import TrainCfg

    section, key = override.split("=")[0].split(".")
    with pytest.raises(ConfigError, match=f"^{section}.{key}=0(.0)?: expected"):
        apply_overrides(TrainCfg(), [override])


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

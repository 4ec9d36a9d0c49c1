"""Gymnasium: a single-world Env that passes gymnasium's own checker, and a vector env that keeps
its declared same-step autoreset (final_obs, final_info) and speaks numpy, so that gymnasium's
wrappers work on it."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch

import olaf.gym  # noqa: F401  (registers the tasks)


def test_make_gives_one_world_that_passes_gymnasiums_env_checker():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("Olaf-Stand-v0")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its advice on unbounded / unnormalized Boxes
        check_env(env.unwrapped)  # spaces, types, seeding and step determinism
    obs, info = env.reset(seed=3)
    assert obs.shape == env.observation_space.shape and obs.dtype == np.float32
    assert isinstance(info["critic"], np.ndarray)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert isinstance(reward, float) and isinstance(terminated, bool)


@pytest.fixture(scope="module")
def shaky_walk():
    """Three walking worlds under large random actions (so they fall within a second), with the
    episode statistics wrapper on top."""
    venv = gym.make_vec("Olaf-Walk-v0", num_envs=3)
    return gym.wrappers.vector.RecordEpisodeStatistics(venv)


def test_the_vector_env_resets_in_the_step_and_hands_out_the_final_observation(shaky_walk):
    venv = shaky_walk
    obs, _ = venv.reset(seed=0)
    rng = np.random.default_rng(0)
    returns = np.zeros(3)
    for _ in range(200):
        a = rng.normal(0.0, 2.0, venv.action_space.shape).astype(np.float32)
        obs, reward, terminated, truncated, info = venv.step(a)
        assert isinstance(obs, np.ndarray) and isinstance(reward, np.ndarray)
        returns += reward
        ended = terminated | truncated
        if ended.any():
            break
    else:
        pytest.fail("no world ended in 200 steps of large random actions")
    assert (info["_final_obs"] == ended).all() and (info["_final_info"] == ended).all()
    for i in np.flatnonzero(ended):
        final = info["final_obs"][i]
        assert final.shape == venv.single_observation_space.shape
        assert not np.allclose(final, obs[i])  # obs[i] is already the next episode's start
        assert info["final_info"]["critic"][i].shape == info["critic"][i].shape
        # gymnasium's own wrapper reads our numpy rewards and flags
        assert info["_episode"][i]
        assert info["episode"]["r"][i] == pytest.approx(returns[i], rel=1e-5)
    for i in np.flatnonzero(~ended):
        assert info["final_obs"][i] is None


def test_torch_output_keeps_the_tensors_on_the_device():
    venv = gym.make_vec("Olaf-Stand-v0", num_envs=2, torch_output=True)
    obs, info = venv.reset(seed=1)
    assert isinstance(obs, torch.Tensor)
    assert obs.shape == (2, venv.single_observation_space.shape[0])
    obs, reward, terminated, truncated, info = venv.step(torch.zeros(venv.action_space.shape))
    assert isinstance(reward, torch.Tensor) and isinstance(info["critic"], torch.Tensor)


def test_warp_is_quiet_when_a_vector_env_is_made(capfd):
    gym.make_vec("Olaf-Stand-v0", num_envs=1, overrides=["sim.backend=warp"])
    out = capfd.readouterr()
    assert "Module " not in out.out + out.err, (out.out + out.err)[:2000]

"""Pretraining the actor on the animation reference (``pretrain.enabled=true``; off by default).

Before PPO's first iteration the actor's mean is fitted by regression to the action that puts
the PD targets on the reference, a*_t = (q̂_{t+1} - q_default) / action_scale, on the states it
visits itself (DAgger, Ross et al. 2011): the first round acts with the reference's current
targets plus the actor's noise (a step behind a*_t, close enough to visit the reference's
states), each later round with the actor being fitted. The network, its inputs and its action
space stay the paper's; only the starting weights differ. The idea: from random weights the
first optimum of the imitation rewards is to stand and shuffle (docs/training.md, "The first
H100 run"), and a policy that starts on the reference steps from the first iteration, leaving
PPO the balance around it. The reference alone falls, though (it needs feedback: about 0.8 falls
per world-second), and on the CPU it has not paid yet: docs/training.md, "Pretraining on the
reference", has the measurement. An option to try on a GPU, not the paper's recipe.

Only a fresh run pretrains (a resumed one has its weights). Everything runs on the training
device in the training environment; the worlds start again afterwards, so that the first
iteration's episodes are PPO's own.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import torch
from tensordict import TensorDict


@dataclass
class PretrainStats:
    """What the pretraining did, for the console and the checkpoint's record."""

    rounds: int
    samples: int
    # the PD targets' RMS error against the reference's on the last round's states, which the
    # actor fitted in the rounds before had not seen (held out), and after fitting them too
    held_out_error_rad: float
    fitted_error_rad: float
    fall_rate: float  # episodes ended by a failure per world-second, last round
    seconds: float

    def line(self, task: str) -> str:
        return (
            f"[{task}] pretrained on the reference: {self.rounds} rounds, {self.samples:,} "
            f"samples; PD targets {math.degrees(self.held_out_error_rad):.2f} deg RMS from the "
            f"reference on new states ({math.degrees(self.fitted_error_rad):.2f} fitted), "
            f"{self.fall_rate:.2f} falls per world-second ({self.seconds:.0f} s)"
        )


def collect(vec_env, actor, steps: int, expert: bool, noise_std: float):
    """``steps`` policy steps in every world; returns (actor observations, targets a*, falls).

    The target of the observation at t is a* at t+1 (the first-order hold brings the PD
    target to a_t at the end of the step, where the reference is at t+1). Pairs across a
    reset are dropped: the reference after a reset belongs to the next episode."""
    env = vec_env.env
    obs_rows, targets = [], []
    falls = torch.zeros((), device=env.device)
    obs = vec_env.get_observations()
    for _ in range(steps):
        with torch.no_grad():
            if expert:
                a = env.reference_action()
                a = a + noise_std * torch.randn_like(a)
            else:
                a = actor(obs, stochastic_output=True)
        policy_obs = obs["policy"]
        obs, _, done, extras = vec_env.step(a)
        keep = ~done
        obs_rows.append(policy_obs[keep])
        targets.append(env.reference_action()[keep])
        falls += (done & ~extras["time_outs"]).sum()
    return torch.cat(obs_rows), torch.cat(targets), float(falls)


def fit(actor, obs: torch.Tensor, target: torch.Tensor, cfg) -> None:
    """Regression of the actor's mean on the targets (MSE in action units), its MLP only: the
    action noise stays where it was."""
    opt = torch.optim.Adam(actor.mlp.parameters(), lr=cfg.learning_rate)
    n = obs.shape[0]
    for _ in range(cfg.gradient_steps):
        idx = torch.randint(0, n, (min(cfg.batch_size, n),), device=obs.device)
        mean = actor(TensorDict({"policy": obs[idx]}, batch_size=[len(idx)]))
        loss = (mean - target[idx]).square().mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()


def target_error(actor, obs: torch.Tensor, target: torch.Tensor, scale: torch.Tensor) -> float:
    """RMS (rad) of the actor's mean PD targets against the reference's."""
    with torch.no_grad():
        mean = actor(TensorDict({"policy": obs}, batch_size=[obs.shape[0]]))
    return float(((mean - target) * scale).square().mean().sqrt())


def pretrain_on_reference(runner, cfg, task: str = "", verbose: bool = True) -> PretrainStats:
    """Fit ``runner``'s actor to the reference by DAgger, then start every world again. (In a
    multi-GPU run every rank fits its own; rsl-rl's first iteration broadcasts rank 0's.)"""
    t0 = time.time()
    vec_env = runner.env
    env = vec_env.env
    runner.alg.train_mode()  # the normalizer updates only in training mode
    actor = runner.alg.get_policy()
    noise = float(actor.distribution.std_param.detach().mean())  # the expert round's noise
    obs_all, tgt_all = [], []
    held_out = fitted = fall_rate = math.nan
    for r in range(cfg.rounds):
        obs, target, falls = collect(vec_env, actor, cfg.steps_per_round, r == 0, noise)
        vec_env.check_health()  # an overflow here is pretraining's, not PPO's first iteration's
        if obs.shape[0] == 0:
            raise RuntimeError("pretraining: every world reset at every step, no samples")
        actor.update_normalization(TensorDict({"policy": obs}, batch_size=[obs.shape[0]]))
        held_out = target_error(actor, obs, target, env.action_scale)
        obs_all.append(obs)
        tgt_all.append(target)
        fall_rate = falls / (env.num_envs * cfg.steps_per_round * env.dt)
        fit(actor, torch.cat(obs_all), torch.cat(tgt_all), cfg)
        fitted = target_error(actor, obs, target, env.action_scale)
        if verbose:
            print(
                f"[{task}] pretraining round {r + 1}/{cfg.rounds}: {obs.shape[0]:,} samples, "
                f"{math.degrees(held_out):.2f} deg RMS before fitting them, "
                f"{math.degrees(fitted):.2f} after, {fall_rate:.2f} falls per world-second",
                flush=True,
            )
    env.restart()
    return PretrainStats(
        rounds=cfg.rounds,
        samples=sum(o.shape[0] for o in obs_all),
        held_out_error_rad=held_out,
        fitted_error_rad=fitted,
        fall_rate=fall_rate,
        seconds=time.time() - t0,
    )

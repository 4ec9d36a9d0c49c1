"""Termination terms: each returns a bool per world. Time-outs are flagged separately by the
termination manager (their config says ``time_out: true``) so PPO bootstraps through them."""

from __future__ import annotations

import torch


def illegal_contact(env) -> torch.Tensor:
    """Head, torso, upper legs or arms touched the ground in any substep of the step (paper:
    early termination on these contacts)."""
    return env.sim.accum.termination_contact.clone()


def time_out(env) -> torch.Tensor:
    return env.episode_step >= env.max_episode_steps


def diverged(env) -> torch.Tensor:
    """Non-finite or exploding physics, or a non-finite action: the world is reset (and
    counted, so it shows in logs)."""
    return env.sim.views.diverged | env.actions.invalid


def path_frame_lost(env, max_distance: float = 0.5) -> torch.Tensor:
    """The torso drifted far from the reference (m): the episode stopped teaching anything."""
    err = env.state.torso_pos_p[:, :2] - env.ref.torso_pos[:, :2]
    return torch.linalg.norm(err, dim=1) > max_distance

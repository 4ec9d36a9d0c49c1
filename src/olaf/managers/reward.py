"""Reward manager: r_t = dt * sum_i w_i * term_i (paper eq. reward, Tables II and III).

Multiplying by the policy step dt (as Isaac Lab and legged_gym do) makes the return independent
of the control rate; the relative weights are the paper's. A weight of 0 drops the term (it is
not evaluated). Episode sums per term are kept for logging under ``Episode_Reward/<term>``
(``olaf.episode_log``), unclipped.

The floor (``reward_floor``): "none" returns the sum; "zero" floors it at 0 (legged_gym's
only_positive_rewards); "survival" floors it at what the survival term paid this step (dt times
its weight while the robot is up, 0 on the step it fails), so that no amount of penalty makes a
step the robot is up worth less than a step after a fall.
"""

from __future__ import annotations

import torch

from olaf import worlds as W
from olaf.managers.base import resolve_term
from olaf.terms import rewards as reward_terms


class RewardManager:
    def __init__(self, cfg: dict, env, floor: str = "none"):
        self.env = env
        self.floor = floor
        self.dt = env.dt
        self.names: list[str] = []
        self.weights: list[float] = []
        self._terms = []
        for name, term in cfg.items():
            fn = resolve_term(reward_terms, "reward", name, term.func, term.params)
            if term.weight == 0.0:
                continue
            setup = getattr(fn, "setup", None)
            if setup is not None:
                setup(env, **term.params)
            self.names.append(name)
            self.weights.append(float(term.weight))
            self._terms.append((fn, dict(term.params)))
        if floor not in ("none", "zero", "survival"):
            raise ValueError(f"reward floor {floor!r}: one of none, zero, survival")
        self._survival = self.names.index("survival") if "survival" in self.names else None
        n = env.num_envs
        self._weights = torch.tensor(self.weights, device=env.device) * self.dt
        self.episode_sums = torch.zeros(n, len(self.names), device=env.device)
        self.last_terms = torch.zeros(n, len(self.names), device=env.device)  # unweighted, per step

    def compute(self, valid: torch.Tensor | None = None) -> torch.Tensor:
        """Weighted sum per world; worlds not ``valid`` (diverged physics) get 0, not NaN."""
        env = self.env
        # one stacking kernel into the kept buffer, not a column copy per term
        if self._terms:  # (every weight 0 leaves none)
            terms = [fn(env, **params) for fn, params in self._terms]
            torch.stack(terms, dim=1, out=self.last_terms)
        if valid is not None:
            self.last_terms.copy_(torch.where(valid[:, None], self.last_terms, 0.0))
        weighted = self.last_terms * self._weights
        self.episode_sums += weighted
        total = weighted.sum(dim=1)
        if self.floor == "survival" and self._survival is not None:
            return torch.maximum(total, weighted[:, self._survival])
        if self.floor != "none":  # "zero", or "survival" with the survival term ablated
            return total.clamp(min=0.0)
        return total

    def episode_returns(self, episode_length_s: float) -> torch.Tensor:
        """(num_envs, terms): each world's episode return so far per term, per second of the
        full episode length (``Episode_Reward/<term>`` once the episode has ended)."""
        return self.episode_sums / episode_length_s

    @property
    def episode_log_keys(self) -> list[str]:
        return [f"Episode_Reward/{n}" for n in self.names]

    def reset(self, env_ids: torch.Tensor) -> None:
        """Zero the episode sums of a selection of worlds (indices or a bool mask)."""
        W.assign(self.episode_sums, env_ids, 0.0)

"""Reward manager: r_t = dt * sum_i w_i * term_i (paper eq. reward, Tables II and III).

Multiplying by the policy step dt (as Isaac Lab and legged_gym do) makes the return independent
of the control rate; the relative weights are the paper's. A weight of 0 drops the term (it is
not evaluated). Episode sums per term are kept for logging under ``Episode_Reward/<term>``
(``olaf.episode_log``).
"""

from __future__ import annotations

import torch

from olaf import worlds as W
from olaf.managers.base import Term, resolve_term
from olaf.terms import rewards as reward_terms


class RewardManager:
    def __init__(self, cfg: dict, env, only_positive: bool = False):
        self.env = env
        self.only_positive = only_positive
        self.dt = env.dt
        self.names: list[str] = []
        self.weights: list[float] = []
        self._terms: list[Term] = []
        for name, term in cfg.items():
            used = term.weight != 0.0
            bound = resolve_term(
                reward_terms, "reward", name, term.func, term.params, env, build=used
            )
            if bound is None:
                continue
            self.names.append(name)
            self.weights.append(float(term.weight))
            self._terms.append(bound)
        self._stateful = [t for t in self._terms if t.stateful]
        n = env.num_envs
        self._weights = torch.tensor(self.weights, device=env.device) * self.dt
        self.episode_sums = torch.zeros(n, len(self.names), device=env.device)
        self.last_terms = torch.zeros(n, len(self.names), device=env.device)  # unweighted, per step

    def compute(self, valid: torch.Tensor | None = None) -> torch.Tensor:
        """Weighted sum per world; worlds not ``valid`` (diverged physics) get 0, not NaN."""
        env = self.env
        # one stacking kernel into the kept buffer, not a column copy per term
        if self._terms:  # (every weight 0 leaves none)
            terms = [term(env) for term in self._terms]
            torch.stack(terms, dim=1, out=self.last_terms)
        if valid is not None:
            self.last_terms.copy_(torch.where(valid[:, None], self.last_terms, 0.0))
        weighted = self.last_terms * self._weights
        self.episode_sums += weighted
        total = weighted.sum(dim=1)
        return total.clamp(min=0.0) if self.only_positive else total

    def episode_returns(self, episode_length_s: float) -> torch.Tensor:
        """(num_envs, terms): each world's episode return so far per term, per second of the
        full episode length (``Episode_Reward/<term>`` once the episode has ended)."""
        return self.episode_sums / episode_length_s

    @property
    def episode_log_keys(self) -> list[str]:
        return [f"Episode_Reward/{n}" for n in self.names]

    def reset(self, env_ids: torch.Tensor) -> None:
        """Zero the episode sums of a selection of worlds (indices or a bool mask), and the
        state of the terms that keep some."""
        W.assign(self.episode_sums, env_ids, 0.0)
        for term in self._stateful:
            term.reset(env_ids)

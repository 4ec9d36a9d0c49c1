"""Termination manager: failures (terminated) and time-outs (truncated), kept apart."""

from __future__ import annotations

import torch

from olaf.managers.base import resolve_term
from olaf.terms import terminations as termination_terms


class TerminationManager:
    def __init__(self, cfg: dict, env):
        self.env = env
        self._terms = []
        for name, t in cfg.items():
            term = resolve_term(termination_terms, "termination", name, t.func, t.params, env)
            assert term is not None  # built (build=True)
            self._terms.append((name, term, t.time_out))
        self.names = [n for n, *_ in self._terms]
        self._stateful = [term for _, term, _ in self._terms if term.stateful]
        self.last = {
            n: torch.zeros(env.num_envs, dtype=torch.bool, device=env.device) for n in self.names
        }
        # the failures of the step being scored (the survival reward is not paid on them)
        self.terminated = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)

    def compute(self) -> tuple[torch.Tensor, torch.Tensor]:
        n, dev = self.env.num_envs, self.env.device
        terminated = torch.zeros(n, dtype=torch.bool, device=dev)
        truncated = torch.zeros(n, dtype=torch.bool, device=dev)
        for name, term, is_time_out in self._terms:
            hit = term(self.env)
            self.last[name] = hit
            if is_time_out:
                truncated |= hit
            else:
                terminated |= hit
        # A world that fails on its last step failed: no bootstrap.
        truncated &= ~terminated
        self.terminated = terminated
        return terminated, truncated

    def reset(self, env_ids) -> None:
        """The state of the terms that keep some, for a selection of worlds."""
        for term in self._stateful:
            term.reset(env_ids)

    def episode_flags(self) -> torch.Tensor:
        """(num_envs, terms) float: which terms hit this step (``Episode_Termination/<term>``,
        the share of ended episodes a term ended, once averaged over finished episodes)."""
        if not self.names:
            return torch.zeros(self.env.num_envs, 0, device=self.env.device)
        return torch.stack([self.last[n] for n in self.names], dim=1).float()

    @property
    def episode_log_keys(self) -> list[str]:
        return [f"Episode_Termination/{n}" for n in self.names]

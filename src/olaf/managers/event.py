"""Event manager: startup, reset and interval events (randomization, pushes, disturbances)."""

from __future__ import annotations

import torch

from olaf.managers.base import resolve_term
from olaf.terms import events as event_terms


class EventManager:
    def __init__(self, cfg: dict, env):
        self.env = env
        self._terms = {"startup": [], "reset": [], "interval": []}
        for name, t in cfg.items():
            fn = resolve_term(event_terms, "event", name, t.func, t.params)
            if t.enabled:
                self._terms[t.mode].append((name, fn, dict(t.params), t.interval_s))
        n = env.num_envs
        self._time_left = [self._draw(n, term[3]) for term in self._terms["interval"]]

    def _draw(self, n: int, interval) -> torch.Tensor:
        lo, hi = interval
        return lo + (hi - lo) * torch.rand(n, device=self.env.device)

    def apply(self, mode: str, env_ids: torch.Tensor) -> None:
        if mode == "interval":
            raise ValueError("interval events run through step(dt)")
        if len(env_ids) == 0:
            return
        for _, fn, params, _ in self._terms[mode]:
            fn(self.env, env_ids, **params)

    def step(self, dt: float) -> None:
        """Advance the interval clocks; fire the events that are due, world by world."""
        for i, (_, fn, params, interval) in enumerate(self._terms["interval"]):
            t = self._time_left[i]
            t -= dt
            due = (t <= 0).nonzero().squeeze(-1)
            if len(due):
                fn(self.env, due, **params)
                t[due] = self._draw(len(due), interval)

    def reset_clocks(self, env_ids: torch.Tensor) -> None:
        for i, term in enumerate(self._terms["interval"]):
            self._time_left[i][env_ids] = self._draw(len(env_ids), term[3])

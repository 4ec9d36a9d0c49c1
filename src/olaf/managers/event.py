"""Event manager: startup, reset and interval events (randomization, pushes, disturbances)."""

from __future__ import annotations

import torch

from olaf import worlds as W
from olaf.managers.base import Term, resolve_term
from olaf.terms import events as event_terms


class EventManager:
    def __init__(self, cfg: dict, env):
        self.env = env
        self._terms: dict[str, list[tuple[Term, tuple[float, float]]]] = {
            "startup": [],
            "reset": [],
            "interval": [],
        }
        self._first = []  # per interval term: the range of its first event after a reset
        for name, t in cfg.items():
            term = resolve_term(
                event_terms, "event", name, t.func, t.params, env, leading=1, build=t.enabled
            )
            if term is not None:
                self._terms[t.mode].append((term, t.interval_s))
                if t.mode == "interval":
                    self._first.append((0.0, t.interval_s[1]) if t.reset_phase else t.interval_s)
        n = env.num_envs
        self._time_left = [self._draw(n, first) for first in self._first]

    def _draw(self, n: int, interval) -> torch.Tensor:
        return W.uniform(n, interval, self.env.device)

    def apply(self, mode: str, env_ids: torch.Tensor) -> None:
        """Run the startup or reset events for a selection of worlds (indices or a bool mask,
        ``olaf.worlds``)."""
        if mode == "interval":
            raise ValueError("interval events run through step(dt)")
        if W.count(env_ids) == 0:
            return
        for term, _ in self._terms[mode]:
            term(self.env, env_ids)

    def step(self, dt: float) -> None:
        """Advance the interval clocks; fire the events that are due, world by world.

        By mask: the event's values are drawn for every world and land where the clock ran
        out, and those clocks are redrawn; no host synchronisation (no nonzero of the due set)."""
        for i, (term, interval) in enumerate(self._terms["interval"]):
            t = self._time_left[i]
            t -= dt
            due = t <= 0
            term(self.env, due)
            W.assign(t, due, self._draw(t.shape[0], interval))

    def reset_clocks(self, env_ids: torch.Tensor) -> None:
        for i, first in enumerate(self._first):
            W.assign(self._time_left[i], env_ids, self._draw(W.count(env_ids), first))

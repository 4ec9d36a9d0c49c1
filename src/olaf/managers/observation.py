"""Observation manager: groups of terms concatenated into one vector per world.

``policy`` is the actor's s_t and g_t with sensor noise; ``critic`` is privileged (noiseless, plus
what a robot cannot measure). Each term: value -> + uniform noise (group with noise on) -> * scale
-> clip. The layout (term names, sizes, offsets) is kept so exports can describe it.
"""

from __future__ import annotations

import math

import torch

from olaf.managers.base import Term, resolve_term
from olaf.terms import observations as obs_terms


class ObservationManager:
    def __init__(self, cfg: dict, env):
        self.env = env
        self.groups: dict[str, list] = {}
        self.layout: dict[str, list[tuple[str, int]]] = {}
        for group, gcfg in cfg.items():
            terms = []
            for name, t in gcfg.terms.items():
                term = resolve_term(obs_terms, "observation", name, t.func, t.params, env)
                assert term is not None  # built (build=True)
                noise = t.noise if gcfg.noise else 0.0
                terms.append((name, term, noise, t.scale, t.clip))
            self.groups[group] = terms
        # One evaluation fixes the sizes; then each group's noise, scale and clip become one
        # vector over its columns, applied to the concatenated group in a kernel each, not per
        # term (a group has up to 17 terms, and a GPU step is bound by its kernel count).
        self._stateful = [t for ts in self.groups.values() for _, t, *_ in ts if t.stateful]
        self._post: dict[str, tuple] = {}
        for group, terms in self.groups.items():
            sizes = [self._raw(term).shape[1] for _, term, *_ in terms]
            self.layout[group] = [(t[0], n) for t, n in zip(terms, sizes, strict=True)]
            self._post[group] = self._columns(terms, sizes)

    def _raw(self, term: Term) -> torch.Tensor:
        x = term(self.env)
        return x[:, None] if x.ndim == 1 else x

    def _columns(self, terms, sizes) -> tuple:
        """(noise amplitude, scale, clip bound) per column, or None where no column needs it."""

        def per_column(values):
            parts = [torch.full((n,), float(v)) for v, n in zip(values, sizes, strict=True)]
            return torch.cat(parts).to(self.env.device)

        _, _, noises, scale, clips = zip(*terms, strict=True)
        noise = [max(v, 0.0) for v in noises]
        clip = [math.inf if v is None else v for v in clips]
        bound = per_column(clip) if any(math.isfinite(v) for v in clip) else None
        return (
            per_column(noise) if any(v > 0.0 for v in noise) else None,
            per_column(scale) if any(v != 1.0 for v in scale) else None,
            None if bound is None else torch.stack((-bound, bound)),
        )

    def _group(self, group: str) -> torch.Tensor:
        """value -> + uniform noise -> * scale -> clip, for the group's terms side by side."""
        x = torch.cat([self._raw(term) for _, term, *_ in self.groups[group]], dim=1)
        noise, scale, clip = self._post[group]
        if noise is not None:  # U(-a, a) per column: U(-1, 1) times its amplitude
            x = x + torch.empty_like(x).uniform_(-1.0, 1.0).mul_(noise)
        if scale is not None:
            x = x * scale
        if clip is not None:
            x = torch.clamp(x, clip[0], clip[1])
        return x

    def compute(self) -> dict[str, torch.Tensor]:
        return {group: self._group(group) for group in self.groups}

    def reset(self, env_ids) -> None:
        """The state of the terms that keep some (history terms), for a selection of worlds."""
        for term in self._stateful:
            term.reset(env_ids)

    def dims(self) -> dict[str, int]:
        return {g: sum(n for _, n in lay) for g, lay in self.layout.items()}

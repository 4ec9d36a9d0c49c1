"""Observation manager: groups of terms concatenated into one vector per world.

``policy`` is the actor's s_t and g_t with sensor noise; ``critic`` is privileged (noiseless, plus
what a robot cannot measure). Each term: value -> + uniform noise (group with noise on) -> * scale
-> clip. The layout (term names, sizes, offsets) is kept so exports can describe it.
"""

from __future__ import annotations

import torch

from olaf import worlds as W
from olaf.managers.base import resolve_term
from olaf.terms import observations as obs_terms


class ObservationManager:
    def __init__(self, cfg: dict, env):
        self.env = env
        self.groups: dict[str, list] = {}
        self.layout: dict[str, list[tuple[str, int]]] = {}
        for group, gcfg in cfg.items():
            terms = []
            for name, t in gcfg.terms.items():
                fn = resolve_term(obs_terms, "observation", name, t.func, t.params)
                noise = t.noise if gcfg.noise else 0.0
                terms.append((name, fn, dict(t.params), noise, t.scale, t.clip))
            self.groups[group] = terms
        # One evaluation fixes the sizes.
        for group, terms in self.groups.items():
            self.layout[group] = [(name, self._term(*rest).shape[1]) for name, *rest in terms]

    def _term(self, fn, params, noise, scale, clip) -> torch.Tensor:
        x = fn(self.env, **params)
        if x.ndim == 1:
            x = x[:, None]
        if noise > 0.0:
            x = x + W.uniform(x.shape, (-noise, noise), x.device)
        x = x * scale
        if clip is not None:
            x = x.clamp(-clip, clip)
        return x

    def compute(self) -> dict[str, torch.Tensor]:
        return {
            group: torch.cat([self._term(*rest) for _, *rest in terms], dim=1)
            for group, terms in self.groups.items()
        }

    def dims(self) -> dict[str, int]:
        return {g: sum(n for _, n in lay) for g, lay in self.layout.items()}

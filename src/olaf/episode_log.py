"""Per-episode statistics for the training log, kept on the device without host syncs.

``OlafEnv.step`` resets its finished worlds by mask every step, so it never knows on the host
how many episodes just ended; a mean over "the worlds that reset this step" would be 0 (or NaN)
on steps where none did and bias what rsl-rl's logger averages. Instead each finished episode's
statistics (its per-term returns, which terminations hit) go into a ring buffer of the last
``size`` finished episodes, like rsl-rl's 100-episode deques, and every step logs the buffer's
mean over its filled slots.

Writing without a sync: the finished worlds' order among this step's finished ones is a
cumulative sum of the mask; world k of them goes to slot ``(head + k) % size`` and every other
world to a dummy slot past the end (one scatter, no nonzero). If more than ``size`` episodes end
in one step, only the last ``size`` of them (in world order) are kept, as a deque would.

Before the first episode has finished the means are 0 (no NaN that would poison torch.mean over
the iteration's steps): with ``init_at_random_ep_len`` that is at most the first few steps of a
training run.
"""

from __future__ import annotations

import torch


class EpisodeLog:
    def __init__(self, keys: list[str], size: int, device):
        if size < 1:
            raise ValueError(f"episode log size must be >= 1, got {size}")
        self.keys = list(keys)
        self.size = int(size)
        # rows 0..size-1: the ring; row ``size``: where the worlds that did not finish write
        self._buffer = torch.zeros(self.size + 1, len(self.keys), device=device)
        self._head = torch.zeros((), dtype=torch.long, device=device)  # next slot to write
        self._filled = torch.zeros((), dtype=torch.long, device=device)

    @property
    def filled(self) -> torch.Tensor:
        """Slots holding an episode (a device scalar, at most ``size``)."""
        return self._filled

    def add(self, done: torch.Tensor, values: torch.Tensor) -> None:
        """Record ``values`` (num_worlds, len(keys)) of the worlds whose episode ended (bool
        mask ``done``), in world order."""
        finished = done.sum()
        rank = torch.cumsum(done, 0) - 1  # 0, 1, ... among this step's finished worlds
        kept = done & (rank >= finished - self.size)
        slot = torch.where(kept, torch.remainder(self._head + rank, self.size), self.size)
        self._buffer[slot] = values.to(self._buffer.dtype)
        self._head.copy_(torch.remainder(self._head + finished, self.size))
        self._filled.copy_(torch.clamp(self._filled + finished, max=self.size))

    def clear(self) -> None:
        """Forget every recorded episode (a restart of all worlds)."""
        self._buffer.zero_()
        self._head.zero_()
        self._filled.zero_()

    def means(self) -> dict[str, torch.Tensor]:
        """Mean of each statistic over the last (up to ``size``) finished episodes; 0 before any
        has finished. Slots not yet written hold 0, so the sum runs over the whole ring."""
        mean = self._buffer[: self.size].sum(dim=0) / self._filled.clamp(min=1)
        return {k: mean[i] for i, k in enumerate(self.keys)}

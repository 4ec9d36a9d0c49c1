"""Wall time by stage of the environment step, for the benchmarks (off by default: free)."""

from __future__ import annotations

import contextlib
import time
from collections import defaultdict

import torch


class StageTimer:
    """``with timer("physics"): ...`` accumulates the stage's wall time when enabled.

    Enabled, it synchronizes the device around each stage so a stage's GPU work is charged to it
    (that sync is what makes profiling slower than the plain step; disabled, nothing happens).
    """

    def __init__(self, device: torch.device, enabled: bool = False):
        self.device = torch.device(device)
        self.enabled = enabled
        self.total_s: dict[str, float] = defaultdict(float)
        self.count: dict[str, int] = defaultdict(int)

    def _sync(self) -> None:
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)

    @contextlib.contextmanager
    def __call__(self, stage: str):
        if not self.enabled:
            yield
            return
        self._sync()
        t0 = time.perf_counter()
        yield
        self._sync()
        self.total_s[stage] += time.perf_counter() - t0
        self.count[stage] += 1

    def reset(self) -> None:
        self.total_s.clear()
        self.count.clear()

    def mean_ms(self) -> dict[str, float]:
        return {k: 1e3 * v / max(self.count[k], 1) for k, v in self.total_s.items()}

"""How long one evaluation of the reference generator f takes (the physics benchmark's row)."""

from __future__ import annotations

import time

import torch

from olaf.kinds import build_generator
from olaf.robot import load_robot


def bench_generator(
    n: int = 8192, kind: str = "walk", device=None, repeats: int = 50, generator=None
) -> dict:
    """Time one evaluation of f for n worlds (random inputs over the full ranges).

    Returns {"seconds": median seconds per call, "min_seconds", "n", "kind", "device"}; CUDA
    is synchronised around every call."""
    device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    gen = generator or build_generator(load_robot(), kind, device=device)
    rng = gen.command_ranges
    lo = torch.tensor([rng[k][0] for k in gen.command_names], device=device)
    hi = torch.tensor([rng[k][1] for k in gen.command_names], device=device)
    gen_ = torch.Generator(device=device).manual_seed(0)
    g = lo + (hi - lo) * torch.rand(n, len(lo), device=device, generator=gen_)
    frame = torch.rand(n, 3, device=device, generator=gen_)
    phase = torch.rand(n, device=device, generator=gen_)

    def sync():
        if device.type == "cuda":
            torch.cuda.synchronize(device)

    for _ in range(3):
        gen(frame, g, phase)
    sync()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        gen(frame, g, phase)
        sync()
        times.append(time.perf_counter() - t0)
    times.sort()
    return {
        "seconds": times[len(times) // 2],  # median: robust to a busy machine
        "min_seconds": times[0],
        "n": n,
        "kind": kind,
        "device": str(device),
    }

"""Wall time by stage of the environment step, for the benchmarks (off by default: free), and
``no_host_sync``: a guard that makes host-device synchronisations raise (tests, benchmarks)."""

from __future__ import annotations

import contextlib
import time
from collections import defaultdict
from collections.abc import Iterator

import numpy as np
import torch


def synchronize(device) -> None:
    """Wait for the device's queued work (a no-op on the CPU): what a timing must do first."""
    device = torch.device(device)
    if device.type == "cuda":
        torch.cuda.synchronize(device)


class StageTimer:
    """``with timer("physics"): ...`` accumulates the stage's wall time when enabled.

    Enabled, it synchronizes the device around each stage so a stage's GPU work is charged to it
    (that sync is what makes profiling slower than the plain step; disabled, nothing happens).
    """

    def __init__(self, device: torch.device, enabled: bool = False):
        self.device = torch.device(device)
        self.enabled = enabled
        self.labelled = False  # stages as torch.profiler ranges ("stage:<name>"), no syncs
        self.total_s: dict[str, float] = defaultdict(float)
        self.count: dict[str, int] = defaultdict(int)

    def _sync(self) -> None:
        synchronize(self.device)

    @contextlib.contextmanager
    def __call__(self, stage: str):
        if self.labelled:
            with torch.profiler.record_function(f"stage:{stage}"):
                yield
            return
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


def launches_by_stage(env, steps: int) -> dict[str, float]:
    """Device work items per ``env.step`` by stage, from torch.profiler: on CUDA the kernels
    (and memcpy/memset) that torch launched inside each stage; on the CPU the ATen operators
    that compute (views and metadata excluded), a proxy for the launches a GPU would see. Warp's
    work is one graph launch per physics step (``sim.step``) and not counted here. On a GPU
    each launch costs the host a few microseconds however small the batch: a step with
    thousands of them is launch-bound until the physics outweighs it."""
    from torch.profiler import ProfilerActivity, profile

    cuda = env.device.type == "cuda"
    activities = [ProfilerActivity.CPU] + ([ProfilerActivity.CUDA] if cuda else [])
    actions = [0.3 * torch.randn(env.num_envs, env.num_actions, device=env.device)] * steps
    env.timer.labelled = True
    try:
        env.step(actions[0])  # labels change what a compiled step traces: recompile it here
        with profile(activities=activities) as prof:
            for a in actions:
                env.step(a)
            if cuda:
                torch.cuda.synchronize(env.device)
    finally:
        env.timer.labelled = False
    counts: dict[str, int] = defaultdict(int)

    def walk(event, stage):
        name = event.name
        if name.startswith("stage:"):
            stage = name[len("stage:") :]
        elif stage is not None:
            if cuda:
                counts[stage] += len(event.kernels)
            elif name.startswith("aten::") and not event.cpu_children and name not in _NO_WORK:
                counts[stage] += 1
        for child in event.cpu_children:
            walk(child, stage)

    for event in prof.events():
        if event.cpu_parent is None:
            walk(event, None)
    return {k: v / steps for k, v in sorted(counts.items(), key=lambda kv: -kv[1])}


# Leaf ATen operators that launch no device work (views, metadata, allocation).
_NO_WORK = {
    "aten::view", "aten::as_strided", "aten::select", "aten::slice", "aten::reshape",
    "aten::unsqueeze", "aten::squeeze", "aten::expand", "aten::permute", "aten::t",
    "aten::transpose", "aten::alias", "aten::empty", "aten::empty_strided", "aten::empty_like",
    "aten::detach", "aten::lift_fresh", "aten::resolve_conj", "aten::resolve_neg",
    "aten::_unsafe_view", "aten::unbind", "aten::split", "aten::chunk", "aten::narrow",
    "aten::result_type", "aten::is_nonzero", "aten::size", "aten::stride", "aten::numel",
}  # fmt: skip


# ---------------------------------------------------------------------------------------------
# Host-sync guard.


class HostSyncError(RuntimeError):
    """A call that waits for the device (or reads device data on the host) ran inside
    ``no_host_sync``."""


def _index_problem(index) -> str | None:
    """Why indexing with ``index`` would synchronise on a GPU, or None."""
    items = index if isinstance(index, tuple) else (index,)
    for i in items:
        if isinstance(i, torch.Tensor) and i.ndim > 0 and i.dtype in (torch.bool, torch.uint8):
            return "a bool mask (a hidden nonzero)"
        if isinstance(i, list | np.ndarray):
            return "a host list or array (copied to the device)"
    return None


@contextlib.contextmanager
def no_host_sync() -> Iterator[None]:
    """Make the calls that synchronise the host with the device raise ``HostSyncError``.

    While active: ``Tensor.item / tolist / cpu / numpy / nonzero / argwhere / masked_select /
    unique``, ``bool()``, ``int()``, ``float()`` and ``operator.index()`` of a tensor, indexing with
    a bool mask (``x[mask]``, ``x[mask] = v``: a hidden nonzero), ``torch.nonzero / argwhere /
    masked_select / unique``, one-argument ``torch.where``, ``Tensor.to`` from a GPU to the host,
    ``torch.cuda.synchronize``, and Warp's ``wp.synchronize*``, ``wp.array.numpy / list``.
    Host data made into a tensor (``torch.tensor``, ``torch.as_tensor(..., device=...)`` of a
    list, array or number) or used as an index (``x[[0, 2]]``, ``x[np_array]``) raises too: on
    a GPU that is a blocking copy; keep such constants as device tensors made once.
    ``len()`` of a tensor is its shape, no sync: allowed.

    These are patched at the Python level, so they catch our code on any device, also on the CPU
    where nothing would stall. Syncs inside a C++ op (an output size that depends on the data)
    are not seen here; on CUDA combine this with ``torch.cuda.set_sync_debug_mode("error")``
    (``olaf.bench.env`` does both). Not thread-safe; meant for tests and benchmarks.
    """
    import warp as wp
    import warp._src.context as wp_context

    patches: list[tuple[object, str, object, bool]] = []

    def patch(owner, name: str, wrap) -> None:
        original = getattr(owner, name, None)
        if original is None:
            return
        # inherited (torch.Tensor's methods from the C base): remove ours again, not shadow it
        patches.append((owner, name, original, name in vars(owner)))
        setattr(owner, name, wrap(original))

    def banned(what: str):
        def wrap(original):
            def raising(*args, **kwargs):
                raise HostSyncError(f"{what} synchronises the host with the device")

            return raising

        return wrap

    for name in ("item", "tolist", "cpu", "numpy", "nonzero", "argwhere", "masked_select"):
        patch(torch.Tensor, name, banned(f"Tensor.{name}()"))
    patch(torch.Tensor, "unique", banned("Tensor.unique()"))
    for name in ("__bool__", "__int__", "__float__", "__index__"):
        patch(torch.Tensor, name, banned(f"{name[2:-2]}(tensor)"))
    for name in ("nonzero", "argwhere", "masked_select", "unique", "unique_consecutive"):
        patch(torch, name, banned(f"torch.{name}()"))
    patch(torch.cuda, "synchronize", banned("torch.cuda.synchronize()"))

    def where(original):
        def checked(condition, *args, **kwargs):
            if not args and not kwargs:
                raise HostSyncError("torch.where(condition) (a nonzero) synchronises the host")
            return original(condition, *args, **kwargs)

        return checked

    patch(torch, "where", where)

    def checked_index(what: str):
        def wrap(original):
            def checked(self, index, *args):
                problem = _index_problem(index)
                if problem is not None:
                    raise HostSyncError(f"{what} with {problem} synchronises")
                return original(self, index, *args)

            return checked

        return wrap

    patch(torch.Tensor, "__getitem__", checked_index("x[index]"))
    patch(torch.Tensor, "__setitem__", checked_index("x[index] = v"))

    def from_host(what: str, device_arg: int | None):
        def wrap(original):
            def checked(data, *args, **kwargs):
                to_device = device_arg is None or (
                    kwargs.get("device", args[device_arg] if len(args) > device_arg else None)
                    is not None
                )
                if to_device and not isinstance(data, torch.Tensor):
                    raise HostSyncError(f"{what} of host data (a blocking copy to the device)")
                return original(data, *args, **kwargs)

            return checked

        return wrap

    patch(torch, "tensor", from_host("torch.tensor()", None))
    # as_tensor without a device is a zero-copy view of host memory (wp.to_torch on the CPU)
    patch(torch, "as_tensor", from_host("torch.as_tensor(..., device=)", 1))

    def to(original):
        def checked(self, *args, **kwargs):
            target = kwargs.get("device", args[0] if args else None)
            if self.device.type != "cpu" and isinstance(target, str | torch.device):
                if torch.device(target).type == "cpu":
                    raise HostSyncError("Tensor.to('cpu') of a device tensor synchronises")
            return original(self, *args, **kwargs)

        return checked

    patch(torch.Tensor, "to", to)

    for module in (wp, wp_context):
        for name in (
            "synchronize",
            "synchronize_device",
            "synchronize_stream",
            "synchronize_event",
        ):
            patch(module, name, banned(f"wp.{name}()"))
    patch(wp.array, "numpy", banned("wp.array.numpy()"))
    patch(wp.array, "list", banned("wp.array.list()"))
    try:
        yield
    finally:
        for owner, name, original, own in reversed(patches):
            if own:
                setattr(owner, name, original)
            else:
                delattr(owner, name)

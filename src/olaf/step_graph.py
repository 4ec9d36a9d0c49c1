"""The environment step recorded as one CUDA graph and replayed (``sim.cuda_graph``).

Why: at 8192 worlds the step's work outside the physics is about 1,400 small kernels.
Launched one by one from Python, the host needs longer to launch them than the GPU needs to run
them and the physics together, so the GPU waits. Replayed as one graph, the host launches once and
a step costs what the GPU computes.

What a recorded step needs from the code it records, and where it gets it:

1. No host synchronisation and no Python branch on device data: the step resets by mask
   (``olaf.worlds``), and the ``no_host_sync`` tests keep it that way.
2. Every tensor the step reads must be where the previous replay left its values. The step's code
   replaces some of its state (``self.phase = torch.remainder(...)``, a new ``RobotState`` each
   step): recorded as written, a replay would leave the new values in the graph's own memory and
   the next replay would read the old buffers again. So the recorded step ends with ``pin``: every
   tensor reachable from the environment before the capture (``state_tensors``) that the step
   replaced is copied back into the buffer it replaced, and the attribute points at that buffer
   again. State tensors never move; the graph reads and writes the same memory every replay.
3. The step's Python code runs once, during the capture, so the step may keep no host-side state:
   a counter it advanced would stop. The capture raises if the step changed any Python value
   reachable from the environment; what the host keeps per step (the inverse-weight schedule,
   the simulator's step count) is ``OlafEnv.after_step``'s, run after every replay.
4. Outputs live in the graph's memory and the next replay overwrites them, so ``replay`` returns
   copies, as the eager step returns new tensors (rsl-rl keeps one step's observations while it
   takes the next).

What the step's Python reads as numbers (reward weights, command ranges, event parameters, any
config value) is baked in at the capture: to change one, build a new environment.

On the CPU there is no CUDA graph, but ``StepGraph(env, record=False)`` runs the same sequence
(body, pin, copies) eagerly every step: the tests check on it that the state never moves and that
the trajectory is the eager step's.
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import types

import torch

_SKIP = {"step_graph", "timer"}  # not state: this object, the benchmarks' stage timer
_MISSING = object()
Path = tuple  # of ("attr", name) and ("item", key) steps from the environment


def _is_walked(obj) -> bool:
    return (
        isinstance(obj, dict | list | types.SimpleNamespace)
        or dataclasses.is_dataclass(obj)
        and not isinstance(obj, type)
        or type(obj).__module__.startswith("olaf.")
    )


def _children(obj):
    if isinstance(obj, dict):
        yield from ((("item", k), v) for k, v in obj.items())
    elif isinstance(obj, list | tuple):
        yield from ((("item", i), v) for i, v in enumerate(obj))
    elif hasattr(obj, "__dict__"):
        yield from ((("attr", k), v) for k, v in vars(obj).items() if k not in _SKIP)


def _walk(root) -> tuple[dict[Path, torch.Tensor], dict[Path, object]]:
    """(tensors, host values): every tensor, and every Python scalar attribute, reachable from
    ``root`` through the project's objects, dataclasses, dicts and lists, by path."""
    tensors: dict[Path, torch.Tensor] = {}
    host: dict[Path, object] = {}
    seen: set[int] = set()

    def visit(obj, path):
        if id(obj) in seen:
            return
        seen.add(id(obj))
        for step, value in _children(obj):
            p = path + (step,)
            if isinstance(value, torch.Tensor):
                tensors.setdefault(p, value)
            elif isinstance(value, bool | int | float | str | type(None)):
                host[p] = value
            elif isinstance(value, tuple):
                visit(value, p)  # read only: a tuple whose tensors change cannot be pinned
            elif _is_walked(value):
                visit(value, p)

    visit(root, ())
    return tensors, host


def state_tensors(env) -> dict[Path, torch.Tensor]:
    return _walk(env)[0]


def host_values(env) -> dict[Path, object]:
    return _walk(env)[1]


def get_path(root, path: Path):
    obj = root
    for kind, key in path:
        obj = obj[key] if kind == "item" else getattr(obj, key)
    return obj


def set_path(root, path: Path, value) -> None:
    parent = get_path(root, path[:-1])
    kind, key = path[-1]
    if isinstance(parent, tuple):
        raise TypeError(f"state in a tuple cannot be pinned: {format_path(path)}")
    if kind == "item":
        parent[key] = value
    else:
        setattr(parent, key, value)


def _get_or_none(root, path: Path):
    try:
        return get_path(root, path)
    except (AttributeError, KeyError, IndexError):
        return None


def format_path(path: Path) -> str:
    return "env" + "".join(f".{k}" if kind == "attr" else f"[{k!r}]" for kind, k in path)


class StepGraph:
    """``env.step_body`` recorded once (with ``record``: as a CUDA graph), replayed per step.

    warmup: eager steps before the capture, on the capture stream, so that every lazy
        initialisation (kernel loads, allocator pools, cached index tensors) happens outside it.
        They are real steps with zero actions: the episodes start 0.06 s later.
    """

    def __init__(self, env, record: bool | None = None, warmup: int = 3):
        self.env = env
        self.record = env.device.type == "cuda" if record is None else bool(record)
        self.capturing = False
        self.action = torch.zeros(env.num_envs, env.num_actions, device=env.device)
        self.graph: torch.cuda.CUDAGraph | None = None
        for _ in range(warmup):
            self._warm()
            env.after_step()
        self._tensors = state_tensors(env)
        # how the physics' solver loop was recorded (see _capture)
        self.solver_loop: str | None = None
        if self.record:
            self._capture()  # records, runs nothing
        else:
            self._run()
            env.after_step()
        # steps taken here (zero actions): what an eager twin must take to stay in step
        self.steps_at_construction = warmup + (0 if self.record else 1)

    # -- recording ---------------------------------------------------------------------------

    def _warm(self) -> None:
        if not self.record:
            self.env.step_body(self.action)
            return
        stream = self.env.sim.torch_stream
        stream.wait_stream(torch.cuda.current_stream())
        with torch.cuda.stream(stream):
            self.env.step_body(self.action)
        torch.cuda.current_stream().wait_stream(stream)

    def _run(self):
        """The recorded sequence: the step, ``pin``, and the log as one tensor (one copy out)."""
        before = host_values(self.env)
        obs, reward, terminated, truncated, extras = self.env.step_body(self.action)
        # a copy of the dict: it is env.obs, whose entries pin() puts back on the state buffers
        self._outputs = (dict(obs), reward, terminated, truncated)
        self._log_keys = list(extras["log"])
        self._log = (
            torch.stack([extras["log"][k].float() for k in self._log_keys])
            if self._log_keys
            else None
        )
        self.pin()
        changed = [
            format_path(p) for p, v in host_values(self.env).items() if before.get(p, _MISSING) != v
        ]
        if changed:
            raise RuntimeError(
                f"the step changed host-side state, which a replayed graph would not: {changed}"
            )

    def _capture(self) -> None:
        """Record ``_run`` on the simulator's stream. Two ways, the first that records cleanly:

        1. with the solver's conditional loop. Warp inserts each conditional node by pausing
           and resuming the capture, which gives it a new capture id; torch routes the
           capture's allocations to the graph's pool by capture id (torch 2.11), so after the
           first pause they go to a second pool by thread (``torch.cuda.use_mem_pool``), and
           afterwards every output is checked to lie in one of the two (memory outside them
           would be reused by eager code while the replays still write it);
        2. with a fixed solver loop (``opt.iterations``), one capture id throughout.
        """
        if self.env.timer.enabled or self.env.timer.labelled:
            raise RuntimeError("switch the stage timer off before recording the step")
        failures = []
        for conditional in (True, False):
            try:
                self._capture_once(conditional)
            except Exception as e:  # a failed capture (or an API this torch lacks): next way
                failures.append(f"conditional={conditional}: {str(e).splitlines()[0]}")
                self.graph = None
                self._restore_buffers()
                continue
            stray = self._outputs_outside_pool()
            if not stray:
                self.solver_loop = "conditional" if conditional else "fixed"
                return
            failures.append(f"conditional={conditional}: outputs outside the graph pool: {stray}")
            self.graph = None
        raise RuntimeError("could not record the step: " + "; ".join(failures))

    def _capture_once(self, conditional: bool) -> None:
        env = self.env
        stream = env.sim.torch_stream
        self.graph = graph = torch.cuda.CUDAGraph()
        # conditional: the graph's own pool until Warp's first pause, then (torch's filter no
        # longer matching the capture id) a second pool by thread, kept as long as the graph.
        # The same pool cannot be both (torch refuses to record to one pool twice).
        self.pool = torch.cuda.MemPool() if conditional else None
        gc_enabled = gc.isenabled()
        gc.disable()  # a collection during capture has corrupted graphs (mjlab, mujoco_warp)
        self.capturing = True
        try:
            with torch.cuda.graph(graph, stream=stream, capture_error_mode="thread_local"):
                routed = (
                    torch.cuda.use_mem_pool(self.pool)
                    if self.pool is not None  # conditional
                    else contextlib.nullcontext()
                )
                with routed, env.sim.external_capture(conditional):
                    self._run()
        finally:
            self.capturing = False
            if gc_enabled:
                gc.enable()
        torch.cuda.current_stream().wait_stream(stream)

    def _restore_buffers(self) -> None:
        """After a capture that failed midway: the state attributes back on their buffers (a
        capture runs nothing, so the buffers still hold the state)."""
        for path, old in self._tensors.items():
            try:
                set_path(self.env, path, old)
            except (AttributeError, KeyError, IndexError, TypeError):
                pass  # a container the failed step left half-built is rebuilt by the next one

    def _outputs_outside_pool(self) -> list[str]:
        """Outputs (made last in the step) whose memory is not in the graph's pool."""
        segments = torch.cuda.memory_snapshot()
        if not segments or "segment_pool_id" not in segments[0]:
            return []  # this torch does not say; nothing to check against
        assert self.graph is not None  # called right after a capture
        pools = {tuple(self.graph.pool())} | ({tuple(self.pool.id)} if self.pool else set())
        ours = [
            (s["address"], s["address"] + s["total_size"])
            for s in segments
            if tuple(s["segment_pool_id"]) in pools
        ]
        obs, reward, terminated, truncated = self._outputs
        named = {f"obs[{k!r}]": v for k, v in obs.items()}
        named.update(reward=reward, terminated=terminated, truncated=truncated)
        if self._log is not None:
            named["log"] = self._log
        return [
            name for name, t in named.items() if not any(lo <= t.data_ptr() < hi for lo, hi in ours)
        ]

    def pin(self) -> None:
        """Put every replaced state tensor's values back into the buffer it replaced, and the
        buffer back where the state is read (see the module's docstring, point 2)."""
        replaced = []
        for path, old in self._tensors.items():
            new = _get_or_none(self.env, path)
            if new is None:
                raise RuntimeError(f"the step removed its state {format_path(path)}")
            if new is old:
                continue
            if new.shape != old.shape or new.dtype != old.dtype:
                raise RuntimeError(
                    f"the step changed the shape or dtype of {format_path(path)}: "
                    f"{tuple(old.shape)} {old.dtype} -> {tuple(new.shape)} {new.dtype}"
                )
            replaced.append((path, old, new))
        # A new value that reads memory this pin overwrites is copied first (order-free).
        written = {o.untyped_storage().data_ptr() for _, o, n in replaced if not _same(o, n)}
        staged = [
            (path, old, new.clone() if new.untyped_storage().data_ptr() in written else new)
            for path, old, new in replaced
        ]
        with torch.no_grad():
            for path, old, new in staged:
                if not _same(old, new):
                    old.copy_(new)
                set_path(self.env, path, old)
        created = sorted(map(format_path, state_tensors(self.env).keys() - self._tensors.keys()))
        if created:
            raise RuntimeError(
                f"the step created new state {created[0]} after the warm-up: a replay "
                "would not carry it; make it in the environment's constructor"
            )

    # -- replay ------------------------------------------------------------------------------

    def replay(self, action: torch.Tensor):
        """One step: (obs, reward, terminated, truncated, extras), new tensors like ``step``'s."""
        self.action.copy_(action)
        if self.graph is not None:
            if any(_get_or_none(self.env, p) is not t for p, t in self._tensors.items()):
                self.pin()  # eager code replaced state since the last replay (evaluation does)
            self.graph.replay()
        else:
            self._run()
        obs, reward, terminated, truncated = self._outputs
        truncated = truncated.clone()
        log = {}
        if self._log is not None:
            log = dict(zip(self._log_keys, self._log.clone().unbind(0), strict=True))
        extras = {"log": log, "time_outs": truncated}
        obs = {k: v.clone() for k, v in obs.items()}
        return obs, reward.clone(), terminated.clone(), truncated, extras


def _same(a: torch.Tensor, b: torch.Tensor) -> bool:
    """The same elements of the same memory (a view made again, e.g. of a simulator array)."""
    return a.data_ptr() == b.data_ptr() and a.stride() == b.stride() and a.shape == b.shape

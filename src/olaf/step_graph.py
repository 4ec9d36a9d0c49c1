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
   the simulator's step count) is ``OlafEnv._after_step``'s, run after every replay.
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
import math
import types

import torch

_SKIP = {"_step_graph", "timer"}  # not state: this object, the benchmarks' stage timer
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


def _walk(root):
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
        self.graph = None
        for _ in range(warmup):
            self._warm()
            env._after_step()
        self._tensors = state_tensors(env)
        self.solver_loop = None  # how the physics' solver loop was recorded (see _capture)
        if self.record:
            self._capture()  # records, runs nothing
        else:
            self._run()
            env._after_step()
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
        self.graph = torch.cuda.CUDAGraph()
        # conditional: the graph's own pool until Warp's first pause, then (torch's filter no
        # longer matching the capture id) a second pool by thread, kept as long as the graph.
        # The same pool cannot be both (torch refuses to record to one pool twice).
        self.pool = torch.cuda.MemPool() if conditional else None
        gc_enabled = gc.isenabled()
        gc.disable()  # a collection during capture has corrupted graphs (mjlab, mujoco_warp)
        self.capturing = True
        try:
            with torch.cuda.graph(self.graph, stream=stream, capture_error_mode="thread_local"):
                routed = (
                    torch.cuda.use_mem_pool(self.pool) if conditional else contextlib.nullcontext()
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


def compare_steps(reference, others: dict, steps: int = 40, action_gain: float = 0.2) -> dict:
    """Step ``reference`` and each of ``others`` (name -> environment, in the same state) with
    the same deterministic policy, a small fixed random linear map of the critic's observation
    (``action_gain`` x tanh: the PD keeps the robots up, so the dynamics do not amplify rounding
    as a tumbling robot's do), seeding the default generator alike before each one's step.
    Worlds that reset in any run draw their start from the generator, and whether torch offsets a
    replay's draws as the eager ops' is its business: they are left out of the comparison from
    their first reset on. Returns, per other, the largest absolute difference from the reference
    in qpos, critic observation and reward on the compared worlds, the qpos difference after each
    step (a bug shows as a jump at one step, rounding as slow growth), and how many worlds were
    compared."""
    dev = reference.device
    gen = torch.Generator(device=dev).manual_seed(1)
    dim = reference.obs["critic"].shape[1]
    weights = 0.05 * torch.randn(dim, reference.num_actions, generator=gen, device=dev)
    # a world some run reset before the comparison (during a warm-up) started elsewhere
    kept = torch.ones_like(reference.episode_step, dtype=torch.bool)
    for env in others.values():
        kept &= env.episode_step == reference.episode_step
    names = list(others)
    worst = {k: {"qpos": 0.0, "critic_obs": 0.0, "reward": 0.0} for k in names}
    by_step = {k: [] for k in names}
    for k in range(steps):
        torch.manual_seed(1000 + k)
        obs_r, rew_r, term_r, trunc_r, _ = reference.step(
            action_gain * torch.tanh(reference.obs["critic"] @ weights)
        )
        kept &= ~(term_r | trunc_r)
        outs = {}
        for name in names:
            env = others[name]
            torch.manual_seed(1000 + k)
            outs[name] = env.step(action_gain * torch.tanh(env.obs["critic"] @ weights))
            kept &= ~(outs[name][2] | outs[name][3])
        for name, (obs, rew, _, _, _) in outs.items():
            d = {
                "qpos": reference.sim.views.qpos - others[name].sim.views.qpos,
                "critic_obs": obs_r["critic"] - obs["critic"],
                "reward": rew_r - rew,
            }
            # selected, not multiplied by the mask: a NaN anywhere compared must stay a NaN
            d = {key: _largest(v.abs()[kept]) for key, v in d.items()}
            worst[name] = {key: _worse(worst[name][key], v) for key, v in d.items()}
            by_step[name].append(d["qpos"])
    return {
        "max_abs_diff": worst,
        "qpos_diff_by_step": by_step,
        "worlds_compared": int(kept.sum()),
    }


def _largest(x: torch.Tensor) -> float:
    """The largest element (NaN if any is NaN; 0 for none)."""
    if x.numel() == 0:
        return 0.0
    return float("nan") if bool(torch.isnan(x).any()) else float(x.max())


def _worse(a: float, b: float) -> float:
    return b if math.isnan(b) or b > a else a


def graph_verdict(recorded: dict, twin: dict, atol: float = 1e-3, factor: float = 10.0):
    """(passed, reason): the recorded step's largest differences from the eager step (qpos,
    critic observation, reward: ``compare_steps``' ``max_abs_diff``), given a second eager run's
    own (``twin``: what the GPU's order of atomic sums alone makes from the same seed). Each
    passes within ``atol``, or within ``factor`` x the twin's where the eager step does not
    even agree with itself that closely. The bound is the twin's worst world: one chaotic world
    there widens it for all (a bug usually moves every world; the step-by-step qpos difference
    shows which it was). The policy's observation is not compared: its sensor noise is drawn
    from the generator, whose offsets in a replay are torch's business."""
    failed, lines = [], []
    for key, value in recorded.items():
        bound = max(atol, factor * twin[key])
        lines.append(f"{key} {value:.2e} (bound {bound:.2e}, eager - eager {twin[key]:.2e})")
        if not value <= bound:  # a NaN fails
            failed.append(key)
    reason = "recorded - eager: " + ", ".join(lines)
    return not failed, reason


def check_step_graph(
    task: str = "olaf_walk",
    num_envs: int = 1024,
    steps: int = 40,
    device: str = "cuda:0",
    overrides=(),
    atol: float = 1e-3,
    action_gain: float = 0.2,
) -> dict:
    """Step one environment eagerly, a second one eagerly (its twin: how far the eager step is
    from itself on this GPU) and a third by its recorded graph, from the same seed, and compare
    (``compare_steps``; 40 steps: before the first disturbance forces are due, at 1 s). What may
    differ is the GPU's order of atomic sums in the solver (and, with a fixed solver loop, its
    extra iterations). Returns the report; raises if the recorded step is further from the
    eager one than ``graph_verdict`` allows."""
    import time

    from olaf.env import make_env

    def build(graph: bool):
        flag = f"sim.cuda_graph={str(graph).lower()}"
        return make_env(
            task, [*overrides, flag], num_envs=num_envs, device=device, reset_by_mask=True
        )

    eager, twin = build(False), build(False)
    t0 = time.perf_counter()
    graphed = build(True)
    capture_s = time.perf_counter() - t0
    zero = torch.zeros(num_envs, eager.num_actions, device=eager.device)
    torch.manual_seed(0)
    for env in (eager, twin):  # to the state the capture's warm-up steps left the recorded one
        for _ in range(graphed._step_graph.steps_at_construction):
            env.step(zero)
    cmp = compare_steps(eager, {"recorded": graphed, "eager_twin": twin}, steps, action_gain)

    def ms_per_step(env, n=20):
        a = torch.zeros(num_envs, env.num_actions, device=env.device)
        torch.cuda.synchronize()
        t0 = time.perf_counter()
        for _ in range(n):
            env.step(a)
        torch.cuda.synchronize()
        return 1e3 * (time.perf_counter() - t0) / n

    report = {"task": task, "num_envs": num_envs, "steps": steps, "action_gain": action_gain, **cmp}
    if eager.device.type == "cuda":  # a first look at the rates (olaf.bench.env measures them)
        report["eager_ms_per_step"] = ms_per_step(eager)
        report["recorded_ms_per_step"] = ms_per_step(graphed)
    report["construct_and_capture_s"] = capture_s
    report["solver_loop"] = graphed._step_graph.solver_loop
    diffs = cmp["max_abs_diff"]
    passed, reason = graph_verdict(diffs["recorded"], diffs["eager_twin"], atol)
    report["verdict"] = reason
    if report["worlds_compared"] < num_envs // 2:
        raise AssertionError(f"too few worlds to compare (most reset): {report}")
    if not passed:
        raise AssertionError(f"the recorded step differs from the eager one: {report}")
    return report


if __name__ == "__main__":
    import argparse
    import json

    ap = argparse.ArgumentParser(
        prog="python -m olaf.step_graph", description=check_step_graph.__doc__
    )
    ap.add_argument("--task", default="olaf_walk")
    ap.add_argument("--worlds", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--action-gain", type=float, default=0.2, help="the policy's action scale")
    a = ap.parse_args()
    if not a.device.startswith("cuda") or not torch.cuda.is_available():
        ap.error(f"the recorded step is a CUDA graph: --device {a.device} has none to check")
    print(
        json.dumps(
            check_step_graph(a.task, a.worlds, a.steps, a.device, action_gain=a.action_gain),
            indent=2,
        )
    )

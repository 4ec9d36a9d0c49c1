"""Environment-step throughput against the physics limit, with a profile by stage.

    python -m olaf.bench.env                                   # CPU: 1, 16, 64 worlds
    python -m olaf.bench.env --device cuda:0 --json docs/bench/env_cuda.json   # 1024, 4096, 8192
    python -m olaf.bench.env --tasks olaf_walk --worlds 64 sim.inertia_constants_every=0

For each task and world count: the bare captured ``mjw.step`` rate (12 substeps, as in
``olaf.bench.physics``), the simulator step with the actuator pipeline, and the full
``OlafEnv.step`` (references, managers, observations, rewards, resets) with random actions, then
a second pass with the stage timer on (it synchronizes around stages, so its total is a little
above the plain step). "env / physics limit" is env steps/s divided by bare physics steps/s / 12.

The sync check (default on CUDA, ``--sync-check`` on the CPU) then steps the environment
``--sync-steps`` times inside ``olaf.profiling.no_host_sync()`` and, on CUDA, with
``torch.cuda.set_sync_debug_mode("error")``, with the simulator's periodic overflow check off
(training runs it once per iteration instead), and reports "host syncs in env.step: none" or
the first offending call.
"""

from __future__ import annotations

import argparse
import contextlib
import sysconfig
import time
import traceback
from pathlib import Path
from typing import NamedTuple

import torch
import warp

from olaf.bench.common import run_tasks, solver_load, task_parser
from olaf.bench.physics import bare_step, bench_worlds, timed
from olaf.bench.report import env_table, stages_table
from olaf.env import make_env
from olaf.profiling import HostSyncError, launches_by_stage, no_host_sync, synchronize
from olaf.sim import default_device


def _is_caller_code(filename: str) -> bool:
    """Whether a traceback frame is this package's or its caller's code: not the sync guard, not
    a library (site-packages, or wherever torch and Warp were imported from: on the GPU host a
    --target directory that is not site-packages)."""
    if filename.startswith("<"):  # generated code (torch.fx, exec): not where to look
        return False
    path = Path(filename).resolve()
    if path.is_relative_to(_PACKAGE):  # even when installed into site-packages
        return path.name != "profiling.py"
    libs = {Path(sysconfig.get_paths()[k]).resolve() for k in ("purelib", "platlib", "stdlib")}
    libs |= {Path(f).resolve().parents[1] for f in (torch.__file__, warp.__file__) if f}
    return not any(path.is_relative_to(d) for d in libs)


_PACKAGE = Path(__file__).resolve().parents[1]  # src/olaf


class Variant(NamedTuple):
    compiled: bool
    cuda_graph: bool

    def __str__(self) -> str:  # the progress line
        on = {True: "on", False: "off"}
        return f"compile {on[self.compiled]}, graph {on[self.cuda_graph]}"


CPU_WORLDS = (1, 16, 64)
CUDA_WORLDS = (1024, 4096, 8192)


def gpu_memory_used_gb(device: torch.device) -> float | None:
    if device.type != "cuda":
        return None
    free, total = torch.cuda.mem_get_info(device)
    return (total - free) / 2**30


def host_sync_check(env, steps: int) -> str:
    """Step ``env`` ``steps`` times with random actions inside ``no_host_sync`` (and CUDA's sync
    debug mode "error" on a GPU); "none", or the first call that synchronised and where.

    A compiled environment (``sim.compile``) is checked by CUDA's sync debug mode alone: the
    guard swaps torch functions, which the compiled graphs guard on, so inside it they would be
    compiled again (the compile itself then runs under the guard) and the code checked would not
    be the code that trains. On the CPU that leaves nothing to check for it."""
    dev = env.device
    cuda = dev.type == "cuda"
    actions = [0.3 * torch.randn(env.num_envs, env.num_actions, device=dev) for _ in range(steps)]
    check_every, timer, by_mask = env.sim.check_every, env.timer.enabled, env.reset_by_mask
    env.sim.check_every, env.timer.enabled = 0, False  # a periodic check would sync by design
    env.reset_by_mask = True  # the GPU's reset path (the CPU's resets by index, with a sync)
    compiled = env.cfg.sim.compile
    if compiled and not cuda:
        env.sim.check_every, env.timer.enabled, env.reset_by_mask = check_every, timer, by_mask
        return "not checked (compiled: CUDA's sync debug mode only, on a GPU)"
    synchronize(dev)
    result = "none" if not compiled else "none (CUDA sync debug mode)"
    try:
        if cuda:
            torch.cuda.set_sync_debug_mode("error")
        with contextlib.nullcontext() if compiled else no_host_sync():
            for a in actions:
                env.step(a)
    except (HostSyncError, RuntimeError) as e:
        # the innermost frame of the caller's code: not the guard, not a library
        frames = traceback.extract_tb(e.__traceback__)
        ours = [f for f in frames if _is_caller_code(f.filename)]
        where = (ours or frames)[-1]
        path = "/".join(Path(where.filename).parts[-2:])
        result = f"{str(e).splitlines()[0]} at {path}:{where.lineno} ({where.name})"
    finally:
        if cuda:
            torch.cuda.set_sync_debug_mode(0)
        env.sim.check_every, env.timer.enabled, env.reset_by_mask = check_every, timer, by_mask
    return result


def bench_env(
    task: str,
    num_worlds: int,
    device: str,
    steps: int,
    warmup: int,
    sync_steps: int = 0,
    compiled: bool = False,
    overrides=(),
    actions: str = "random",
    cuda_graph: bool = False,
) -> dict:
    if compiled:  # every env shares the compiled functions' cache: start each row afresh
        torch._dynamo.reset()
    # as training runs it: no overflow check inside the step; one at the end (below)
    overrides = [
        "sim.backend=warp",  # this benchmark measures MuJoCo-Warp against its own bare step
        *overrides,
        f"sim.compile={str(compiled).lower()}",
        f"sim.cuda_graph={str(cuda_graph).lower()}",
    ]
    env = make_env(task, overrides, num_envs=num_worlds, device=device, health_check_every=0)
    dev = env.device
    physics = bench_worlds(
        env.robot, num_worlds, device, steps=steps, warmup=warmup, use_graph=True
    )

    def action():
        # random: worlds topple and reset (the most reset work); zero: the PD holds the default
        # pose, most worlds stand, as with a policy that has learned to
        if actions == "zero":
            return torch.zeros(num_worlds, env.num_actions, device=dev)
        return 0.3 * torch.randn(num_worlds, env.num_actions, device=dev)

    def run(n):
        for _ in range(n):
            env.step(action())

    run(warmup)
    synchronize(dev)
    t0 = time.perf_counter()
    run(steps)
    synchronize(dev)
    env_s = time.perf_counter() - t0
    # The simulator step alone on the states this env reached (fallen robots cost the solver
    # more than the standing ones of the physics benchmark): what the managers and resets add
    # on top of their own physics.
    snapshot = env.sim.save_state()
    own_physics_s = timed(env.sim, env.sim.step, steps)
    env.sim.check()  # an overflow here would be undone by load_state, and the time meaningless
    # and the bare mjw.step from the same states: the physics limit, on these states
    env.sim.load_state(snapshot)
    bare = bare_step(env.sim, use_graph=True)
    bare()
    env.sim.load_state(snapshot)
    own_bare_s = timed(env.sim, bare, steps)
    env.sim.check()
    env.sim.load_state(snapshot)
    solver = solver_load(env.sim)  # what these states cost the solver (host reads)
    env.sim.load_state(snapshot)

    if cuda_graph:  # one replay: no stages inside to time or count
        stages, launches = {"graph_replay": 1e3 * env_s / steps}, {}
    else:
        env.timer.enabled = True
        run(1)  # a compiled step recompiles for the timer's syncs: not inside the timed pass
        env.timer.reset()
        run(steps)
        env.timer.enabled = False
        stages = env.timer.mean_ms()
        launches = launches_by_stage(env, steps=3)
    host_syncs = host_sync_check(env, sync_steps) if sync_steps > 0 else None
    env.check_health()  # raises if a buffer overflowed: the numbers would be meaningless

    env_rate = num_worlds * steps / env_s
    limit = physics["bare_physics_steps_per_s"] / env.sim.decimation
    return {
        "task": task,
        "num_worlds": num_worlds,
        "compiled": compiled,
        "cuda_graph": cuda_graph,
        # recorded: the solver's loop as a conditional node (stops when every world converged) or
        # fixed at its iteration limit (see olaf.step_graph); eager: stops when converged
        "solver_loop": env.step_graph.solver_loop if env.step_graph is not None else None,
        "steps": steps,
        "bare_physics_steps_per_s": physics["bare_physics_steps_per_s"],
        "sim_policy_steps_per_s": physics["full_policy_steps_per_s"],
        "env_steps_per_s": env_rate,
        "env_ms_per_step": 1e3 * env_s / steps,
        "env_over_physics_limit": env_rate / limit,
        "actions": actions,
        "sim_ms_on_env_states": 1e3 * own_physics_s / steps,
        "env_over_own_physics": own_physics_s / env_s,
        "bare_ms_on_env_states": 1e3 * own_bare_s / steps,
        "env_over_own_bare_physics": own_bare_s / env_s,
        "solver": solver,
        "stages_ms": stages,
        # torch launches per step by stage (CPU: computing ATen ops); physics is one Warp graph
        "launches_per_step": launches,
        "gpu_memory_used_gb": gpu_memory_used_gb(dev),
        "host_syncs_in_env_step": host_syncs,  # None: not checked
    }


def print_table(rows: list[dict], device: str) -> None:
    print(f"\nOlaf environment step on {device} (rates summed over worlds)\n")
    print(env_table({"rows": rows}))
    print(stages_table({"rows": rows}, every_row=True))


def main(argv=None) -> list[dict]:
    ap = task_parser(__doc__, warmup=3, prog="python -m olaf.bench.env")
    ap.add_argument("--steps", type=int, default=None, help="timed steps (CPU 10, CUDA 100)")
    ap.add_argument(
        "--sync-check",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="step inside no_host_sync (+ CUDA sync debug mode); default: on for CUDA",
    )
    ap.add_argument("--sync-steps", type=int, default=20, help="steps of the sync check")
    ap.add_argument(
        "--actions",
        choices=("random", "zero"),
        default="random",
        help="random (worlds topple and reset) or zero (the PD holds the default pose)",
    )
    ap.add_argument(
        "--compile",
        choices=("off", "on", "both"),
        default=None,
        help="sim.compile (torch.compile the managers); default: both on CUDA, off on the CPU",
    )
    ap.add_argument(
        "--cuda-graph",
        choices=("off", "on", "both"),
        default="off",
        help="sim.cuda_graph (replay the whole step as one CUDA graph; CUDA only)",
    )
    args = ap.parse_args(argv)
    device = args.device or default_device()
    cuda = device.startswith("cuda")
    worlds = args.worlds or (CUDA_WORLDS if cuda else CPU_WORLDS)
    steps = args.steps or (100 if cuda else 10)
    if args.cuda_graph != "off" and not cuda:
        ap.error("--cuda-graph records a CUDA graph: it needs --device cuda:N")
    sync_check = cuda if args.sync_check is None else args.sync_check
    sync_steps = args.sync_steps if sync_check else 0

    choice = {"off": [False], "on": [True], "both": [False, True]}
    variants = [
        Variant(c, g)
        for g in choice[args.cuda_graph]
        for c in choice[args.compile or ("both" if cuda else "off")]
    ]

    def measure(task, n, variant):
        compiled, graph = variant
        return bench_env(
            task, n, device, steps, args.warmup, sync_steps, compiled, args.overrides,
            args.actions, graph,
        )  # fmt: skip

    return run_tasks("bench.env", args, device, worlds, measure, print_table, variants)


if __name__ == "__main__":
    main()

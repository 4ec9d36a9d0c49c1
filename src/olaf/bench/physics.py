"""Physics throughput: bare mjw.step versus the full simulator step with the actuator pipeline.

    python -m olaf.bench.physics                       # CPU: 1, 16, 64 worlds, a few steps
    python -m olaf.bench.physics --device cuda:0       # GPU: 1024, 4096, 8192 worlds
    python -m olaf.bench.physics --device cuda:0 --json docs/bench/physics_cuda.json  # the table
    python -m olaf.bench.report --update docs/performance.md    # refills docs/performance.md

"bare" replays a graph of ``decimation`` plain ``mjw.step`` calls (plain launches with
--no-graph); "full" is ``Simulator.step``: the same substeps plus the actuator pipeline, contact
and impact accumulators, the kinematics refresh and the health check, captured as one graph. Both
start from the standing keyframe settled for 0.1 s under PD; "full" keeps holding the pose, "bare"
keeps the last (holding) torques, so both see the same contacts. Rates are summed over worlds:
physics steps/s counts substeps (600 Hz), policy steps/s ``Simulator.step`` calls (50 Hz).
"ref f ms" is one evaluation of the walking reference generator for the same worlds.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco_warp as mjw
import torch
import warp as wp

from olaf.bench.common import device_meta, run_rows, solver_load
from olaf.bench.generator import bench_generator
from olaf.bench.report import physics_table
from olaf.robot import load_robot
from olaf.sim import Simulator, check_graph, default_device

CPU_WORLDS = (1, 16, 64)
CUDA_WORLDS = (1024, 4096, 8192)


def timed(sim, fn, steps: int) -> float:
    sim.sync()
    t0 = time.perf_counter()
    for _ in range(steps):
        fn()
    sim.sync()
    return time.perf_counter() - t0


def bare_step(sim, use_graph: bool = True):
    """A callable: one policy step of plain ``mjw.step`` substeps with ``ctrl`` held as it is
    (no actuator pipeline, no accumulators): the bare physics, captured as a graph or launched
    plainly. Holding the torques the PD settled at, robots sag over many steps."""

    def launches():
        for _ in range(sim.decimation):
            mjw.step(sim.model, sim.data)

    if use_graph:
        graph = sim.capture_graph(launches)
        return lambda: sim.launch_graph(graph)

    def plain():
        with sim.scoped():
            launches()

    return plain


def bench_worlds(robot, num_worlds: int, device: str, steps: int, warmup: int, use_graph: bool):
    t0 = time.perf_counter()
    sim = Simulator(robot, num_worlds, device=device, use_graph=use_graph, check_every=0)
    setup_s = time.perf_counter() - t0
    targets = torch.as_tensor(robot.default_joint_pos("backbone"), dtype=torch.float32)
    sim.set_targets(targets.to(sim.torch_device).expand(num_worlds, -1))
    for _ in range(5):  # settle under PD, so ctrl holds the robot up for the bare steps too
        sim.step()
    start = sim.save_state()

    bare = bare_step(sim, use_graph)
    for _ in range(warmup):
        bare()
    bare_s = timed(sim, bare, steps)

    sim.load_state(start)
    for _ in range(warmup):
        sim.step()
    full_s = timed(sim, sim.step, steps)
    sim.check()  # raises if the run overflowed a buffer: the numbers would be meaningless
    solver = solver_load(sim)  # the contacts and solver iterations the full step paid for
    # The reference generator runs once per policy step beside the simulator step (issue: it must
    # cost well under it); timed here at the same world count and device.
    ref = bench_generator(num_worlds, "walk", device=sim.torch_device, repeats=max(steps, 5))
    graph_report = None
    if use_graph:  # a GPU's contact order may differ beyond atol: recorded, the row kept
        graph_report = check_graph(sim, steps=2, raise_on_difference=False)
        if not graph_report["agrees"]:
            print(
                f"warning: {num_worlds} worlds: the captured step differs from plain launches "
                f"beyond 1e-4: {graph_report['max_abs_diff']}",
                file=sys.stderr,
            )

    physics_steps = num_worlds * steps * sim.decimation
    return {
        "num_worlds": num_worlds,
        "steps": steps,
        "graph": use_graph,
        "setup_s": setup_s,
        "bare_physics_steps_per_s": physics_steps / bare_s,
        "full_physics_steps_per_s": physics_steps / full_s,
        "full_policy_steps_per_s": num_worlds * steps / full_s,
        "full_ms_per_policy_step": 1e3 * full_s / steps,
        "pipeline_overhead": full_s / bare_s - 1.0,
        "reference_ms": 1e3 * ref["seconds"],
        "reference_over_step": 1e3 * ref["seconds"] / (1e3 * full_s / steps),
        "nconmax": sim.nconmax,
        "njmax": sim.njmax,
        "check_graph": graph_report,
        "solver": solver,
    }


def print_table(rows: list[dict], device: str) -> None:
    print(f"\nOlaf physics throughput on {device} (summed over worlds)\n")
    print(physics_table({"results": rows}))


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(
        prog="python -m olaf.bench.physics",
        description=__doc__,
        formatter_class=argparse.RawTextHelpFormatter,
    )
    ap.add_argument(
        "--device", default=None, help="warp device: cpu, cuda:0 (default: cuda if present)"
    )
    ap.add_argument("--worlds", type=int, nargs="+", default=None, help="world counts to run")
    ap.add_argument("--steps", type=int, default=None, help="timed policy steps (CPU 10, CUDA 200)")
    ap.add_argument("--warmup", type=int, default=2, help="untimed policy steps before timing")
    ap.add_argument("--no-graph", action="store_true", help="plain launches instead of graphs")
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    args = ap.parse_args(argv)

    device = args.device or default_device()
    cuda = wp.get_device(device).is_cuda
    worlds = args.worlds or (CUDA_WORLDS if cuda else CPU_WORLDS)
    steps = args.steps or (200 if cuda else 10)
    robot = load_robot()
    meta = device_meta(device) | {
        "decimation": 12,
        "physics_dt": float(robot.model.opt.timestep),
    }
    rows = run_rows(
        "bench.physics",
        [(n,) for n in worlds],
        lambda n: bench_worlds(robot, n, device, steps, args.warmup, not args.no_graph),
        args.json,
        meta,
        key="results",
    )
    print_table(rows, f"{device} ({meta['device_name']})")
    if args.json is not None:
        print(f"wrote {args.json}")
    return rows


if __name__ == "__main__":
    main()

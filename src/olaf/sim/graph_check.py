"""Does the captured policy step do what the plain launches do? (CUDA graph or CPU capture.)"""

from __future__ import annotations

import time

import torch

from olaf.sim.simulator import Simulator


def check_graph(
    sim: Simulator,
    steps: int = 3,
    atol: float = 1e-4,
    q_target: torch.Tensor | None = None,
    raise_on_difference: bool = True,
) -> dict:
    """Run ``steps`` policy steps with plain launches and, from the same state, with the graph.

    Compares qpos, qvel, temperatures and the accumulators; restores the state afterwards.
    Returns a report (max differences, ms per step of each path); raises AssertionError if the
    graph is missing or the paths disagree by more than ``atol``. On GPUs contact order is not
    deterministic (atomics), so the two paths may differ at float32 round-off that the solver
    amplifies slightly; ``atol`` allows for it. On the CPU device they agree bitwise.
    ``raise_on_difference=False`` (benchmarks) records a difference beyond ``atol`` in the report
    (``agrees``) instead; a missing graph or a non-finite state always raises.
    """
    if sim.graph is None:
        raise AssertionError(
            "the simulator has no captured graph (use_graph=False or capture failed)"
        )
    start = sim.save_state()
    if q_target is not None:
        sim.set_targets(q_target)
    targets = sim.views.q_target.clone()

    def run(use_graph: bool) -> tuple[dict[str, torch.Tensor], float]:
        sim.load_state(start)
        sim.set_targets(targets)
        graph, sim.graph = sim.graph, (sim.graph if use_graph else None)
        try:
            t0 = time.perf_counter()
            for _ in range(steps):
                sim.step()
            sim.sync()
            elapsed = (time.perf_counter() - t0) / steps
        finally:
            sim.graph = graph
        v, a = sim.views, sim.accum
        out = {
            "qpos": v.qpos, "qvel": v.qvel, "xpos": v.xpos, "temperature": v.temperature,
            "torque": a.torque, "foot_dvz_sq": a.foot_dvz_sq, "foot_contact": a.foot_contact,
            "step_count": v.step_count,
        }  # fmt: skip
        return {k: x.clone() for k, x in out.items()}, elapsed

    eager, eager_s = run(False)
    graph, graph_s = run(True)
    sim.load_state(start)

    diffs = {k: float((eager[k].double() - graph[k].double()).abs().max()) for k in eager}
    report = {
        "device": str(sim.device),
        "num_worlds": sim.num_worlds,
        "steps": steps,
        "max_abs_diff": diffs,
        "eager_ms_per_step": 1e3 * eager_s,
        "graph_ms_per_step": 1e3 * graph_s,
        "finite": bool(torch.isfinite(graph["qpos"]).all()),
    }
    bad = {k: d for k, d in diffs.items() if not d <= atol}
    report["agrees"] = not bad
    if not report["finite"] or (bad and raise_on_difference):
        raise AssertionError(f"captured step differs from plain launches: {bad} (report {report})")
    return report

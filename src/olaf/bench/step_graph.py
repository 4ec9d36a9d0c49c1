"""The recorded step (``sim.cuda_graph``, ``olaf.step_graph``) against the eager one, on a GPU:

    python -m olaf.bench.step_graph --worlds 1024 --steps 40

Three environments from the same seed, stepped alike: the eager step, its eager twin (how far
the eager step is from itself on this GPU: the order of atomic sums in the solver) and the
recorded one; the recorded step passes when it is no further from the eager one than the twin
allows (``graph_verdict``). ``scripts/gpu_session.sh`` runs it once per host.
"""

from __future__ import annotations

import math
import time

import torch

from olaf.env import make_env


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
    by_step: dict[str, list[float]] = {k: [] for k in names}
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
        for _ in range(graphed.step_graph.steps_at_construction):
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
    report["solver_loop"] = graphed.step_graph.solver_loop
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
        prog="python -m olaf.bench.step_graph", description=check_step_graph.__doc__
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

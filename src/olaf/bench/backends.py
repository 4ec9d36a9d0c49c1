"""The two physics backends on the CPU, side by side in one run: the full environment step and
end-to-end PPO (as ``train.py`` runs it) with MuJoCo-Warp on Warp's CPU device and with C MuJoCo.

    python -m olaf.bench.backends --json docs/bench/backends_cpu.json      # 64, 128, 256 worlds

Each size runs both backends back to back, so their ratio is measured under the same load (these
machines are shared and noisy: read the ratios, not the absolute rates). The floors (issue 35):
at 128 worlds, C MuJoCo's environment step at least 5x and its PPO at least 4x Warp's.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from olaf.bench.common import device_meta, write_json
from olaf.bench.train import bench_ppo
from olaf.env import make_env

WORLDS = (64, 128, 256)
BACKENDS = ("warp", "mujoco")
FLOORS = {"env": 5.0, "ppo": 4.0}  # C MuJoCo over Warp-CPU at FLOOR_WORLDS
FLOOR_WORLDS = 128


def bench_env_step(task: str, num_worlds: int, backend: str, steps: int, warmup: int) -> dict:
    """The whole environment step with random actions (worlds topple and reset, as early in
    training), as training runs it: no overflow check inside the step."""
    env = make_env(
        task, [f"sim.backend={backend}"], num_envs=num_worlds, device="cpu", health_check_every=0
    )
    gen = torch.Generator().manual_seed(0)

    def run(n: int) -> None:
        for _ in range(n):
            env.step(0.3 * torch.randn(num_worlds, env.num_actions, generator=gen))

    run(warmup)
    t0 = time.perf_counter()
    run(steps)
    seconds = time.perf_counter() - t0
    env.timer.enabled = True
    run(max(steps // 2, 1))
    stages = env.timer.mean_ms()
    return {
        "env_steps_per_s": num_worlds * steps / seconds,
        "env_ms_per_step": 1e3 * seconds / steps,
        "stages_ms": stages,
    }


def measure(task: str, num_worlds: int, args) -> dict:
    row: dict = {"task": task, "num_worlds": num_worlds}
    for backend in BACKENDS:
        print(f"[backends] {task}, {num_worlds} worlds, {backend}: env step ...", flush=True)
        env = bench_env_step(task, num_worlds, backend, args.steps, args.warmup)
        print(f"[backends] {task}, {num_worlds} worlds, {backend}: PPO ...", flush=True)
        ppo = bench_ppo(
            task, num_worlds, "cpu", args.iterations, 1, overrides=[f"sim.backend={backend}"]
        )
        row[backend] = {**env, "ppo_steps_per_s": ppo["ppo_steps_per_s"], "ppo": ppo}
    row["env_ratio"] = row["mujoco"]["env_steps_per_s"] / row["warp"]["env_steps_per_s"]
    row["ppo_ratio"] = row["mujoco"]["ppo_steps_per_s"] / row["warp"]["ppo_steps_per_s"]
    # PPO's learning phase is the same work on either backend: were C MuJoCo's collection
    # free, its iteration would still take the learning phase, which caps the ratio
    w, m = row["warp"]["ppo"], row["mujoco"]["ppo"]
    row["ppo_ratio_bound"] = (w["collect_s_per_iteration"] + w["learn_s_per_iteration"]) / m[
        "learn_s_per_iteration"
    ]
    return row


def print_table(rows: list[dict]) -> None:
    print(
        "| task | worlds | env steps/s warp | env steps/s mujoco | env ratio "
        "| PPO steps/s warp | PPO steps/s mujoco | PPO ratio |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        w, m = r["warp"], r["mujoco"]
        print(
            f"| {r['task']} | {r['num_worlds']} | {w['env_steps_per_s']:,.0f} "
            f"| {m['env_steps_per_s']:,.0f} | {r['env_ratio']:.2f} x "
            f"| {w['ppo_steps_per_s']:,.0f} | {m['ppo_steps_per_s']:,.0f} "
            f"| {r['ppo_ratio']:.2f} x |"
        )
    for r in rows:
        if r["num_worlds"] == FLOOR_WORLDS:
            for key in ("env", "ppo"):
                got, floor = r[f"{key}_ratio"], FLOORS[key]
                verdict = "met" if got >= floor else "NOT met"
                print(
                    f"floor {key} at {FLOOR_WORLDS} worlds ({r['task']}): {got:.2f} x against "
                    f"{floor} x: {verdict}"
                )
            m = r["mujoco"]["ppo"]
            print(
                f"PPO ratio with C MuJoCo's collection taking no time at all: at most "
                f"{r['ppo_ratio_bound']:.2f} x (its learning phase, "
                f"{m['learn_s_per_iteration']:.2f} s per iteration, stays)"
            )


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(
        prog="python -m olaf.bench.backends",
        description=__doc__,
        formatter_class=argparse.RawTextHelpFormatter,
    )
    ap.add_argument("--tasks", nargs="+", default=["olaf_walk"])
    ap.add_argument("--worlds", type=int, nargs="+", default=list(WORLDS))
    ap.add_argument("--steps", type=int, default=60, help="timed environment steps per row")
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--iterations", type=int, default=2, help="timed PPO iterations per row")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    meta = {**device_meta("cpu"), "threads": torch.get_num_threads()}
    rows = []
    for task in args.tasks:
        for n in args.worlds:
            rows.append(measure(task, n, args))
            write_json(args.json, meta, rows)
    print_table(rows)
    if args.json:
        print(f"wrote {args.json}")
    return rows


if __name__ == "__main__":
    main()

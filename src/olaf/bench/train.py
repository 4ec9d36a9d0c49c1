"""End-to-end PPO throughput: collection and learning of full training iterations.

    python -m olaf.bench.train                                  # CPU: 1, 16 and 64 worlds
    python -m olaf.bench.train --device cuda:0 --json docs/bench/train_cuda_sizes.json  # 1024..8192

Each row builds the task's environment and the training runner exactly as ``train.py`` does
(same networks, PPO settings and logging to a scratch run directory), runs ``--warmup``
iterations, then times ``--iterations`` more. rsl-rl measures each iteration's collection
(``num_steps_per_env`` environment steps with policy inference and storage) and learning (returns,
epochs of mini-batches); environment steps per second is ``num_steps_per_env * worlds`` over the
sum. The paper's run is 8192 worlds x 100k iterations in about two days on one RTX 4090, which is
about 114k environment steps per second end to end.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import time
from pathlib import Path

import torch
import warp as wp

os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")  # rsl-rl imports GitPython

from olaf.bench.common import run_tasks, task_parser
from olaf.bench.env import gpu_memory_used_gb
from olaf.bench.report import PAPER_STEPS_PER_S, train_table
from olaf.env import OlafEnv
from olaf.profiling import synchronize
from olaf.rl.checkpoint import checkpoint_infos
from olaf.rl.runner import OlafRunner
from olaf.rl.vecenv import OlafVecEnv
from olaf.sim import default_device
from olaf.tasks import load_task
from olaf.train_cfg import TrainCfg

CPU_WORLDS = (1, 16, 64)
CUDA_WORLDS = (1024, 4096, 8192)


def bench_ppo(
    task: str, num_worlds: int, device: str, iterations: int, warmup: int, overrides=()
) -> dict:
    cfg = load_task(task, [*overrides, f"sim.num_envs={num_worlds}", f"sim.device={device}"])
    train = dataclasses.replace(TrainCfg(task=task), device=device)
    # as train.py builds it: the overflow check runs once per iteration, not inside the step
    env = OlafEnv(cfg, num_envs=num_worlds, device=device, health_check_every=0)
    times: list[tuple[float, float]] = []
    with tempfile.TemporaryDirectory() as log_dir:
        runner = OlafRunner(
            OlafVecEnv(env), train, Path(log_dir), device, checkpoint_infos(env, cfg, train)
        )
        log = runner.logger.log

        def timed_log(it, start_it, total_it, collect_time, learn_time, *a, **kw):
            times.append((collect_time, learn_time))
            log(it, start_it, total_it, collect_time, learn_time, *a, **kw)

        # wraps this one logger's bound method, which mypy refuses for any method
        runner.logger.log = timed_log  # type: ignore[method-assign]
        t0 = time.perf_counter()
        runner.learn(warmup + iterations, init_at_random_ep_len=True)
        synchronize(device)
        wall = time.perf_counter() - t0
        runner.logger.writer.close()
    collect = sum(c for c, _ in times[warmup:]) / iterations
    learn = sum(lr for _, lr in times[warmup:]) / iterations
    steps = train.runner.num_steps_per_env * num_worlds
    row = {
        "task": task,
        "num_worlds": num_worlds,
        "compiled": cfg.sim.compile,
        "cuda_graph": cfg.sim.cuda_graph,
        "iterations": iterations,
        "collect_s_per_iteration": collect,
        "learn_s_per_iteration": learn,
        "collect_steps_per_s": steps / collect,
        "ppo_steps_per_s": steps / (collect + learn),
        "wall_s_incl_warmup": wall,
        "gpu_memory_used_gb": gpu_memory_used_gb(torch.device(device)),
    }
    env.close()
    return row


def print_table(rows: list[dict], device: str) -> None:
    print(f"\nOlaf PPO iteration on {device} (24 steps per world per iteration)\n")
    print(train_table({"rows": rows}))
    print(f"(paper: {PAPER_STEPS_PER_S:,.0f} env steps/s end to end on one RTX 4090)")


def main(argv=None) -> list[dict]:
    ap = task_parser(__doc__, warmup=2, prog="python -m olaf.bench.train")
    ap.add_argument("--iterations", type=int, default=None, help="timed (CPU 2, CUDA 10)")
    args = ap.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    device = args.device or default_device()
    cuda = device.startswith("cuda")
    worlds = args.worlds or (CUDA_WORLDS if cuda else CPU_WORLDS)
    iterations = args.iterations or (10 if cuda else 2)

    def measure(task, n):
        return bench_ppo(task, n, device, iterations, args.warmup, args.overrides)

    return run_tasks("bench.train", args, device, worlds, measure, print_table)


if __name__ == "__main__":
    main()

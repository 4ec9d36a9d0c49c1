"""rsl-rl's OnPolicyRunner set up for Olaf: checkpoints, console, Ctrl-C, multi-GPU on CPU too.

What changes against the stock runner, and why:
- checkpoints are written atomically (temporary file + rename), carry the Olaf metadata, and
  are named after the iterations done (``model_3.pt`` after three iterations);
- one compact console line per iteration; rsl-rl's full block goes to ``train.log`` in the run;
- Ctrl-C (or SIGTERM) finishes the running iteration, saves and returns; a second one aborts;
- distributed runs may use the CPU and gloo (rsl-rl hardcodes NCCL on ``cuda:<local rank>``),
  which is how the multi-GPU code path is tested without GPUs;
- the simulator's buffer-overflow check (a host sync) runs once per iteration, from an
  iteration callback, instead of inside the environment step (train.py builds the environment
  with ``health_check_every=0``): an overflow is caught at the end of the iteration it happened
  in, after that iteration's update and before it is logged or saved.

This module is the one place that knows rsl-rl beyond its public API (``OnPolicyRunner(env,
cfg, log_dir, device)``, ``learn``, ``alg.save`` / ``load`` / ``get_policy``, the ``Logger``
constructor): ``RSL_RL_INTERNALS`` lists each other name it uses and why, and
tests/test_rsl_rl_adapter.py fails, naming the moved one, on an rsl-rl release that moves any.
"""

from __future__ import annotations

import contextlib
import datetime
import io
import math
import os
import re
import signal
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.utils.logger import Logger

from olaf.config import ConfigError
from olaf.paths import SOURCE_TREE
from olaf.rl.checkpoint import recorded_env_steps, save_atomic
from olaf.train_cfg import TrainCfg, rsl_rl_dict

# (class, attribute) of rsl-rl 6.1 -> why this module needs it
RSL_RL_INTERNALS: dict[tuple[str, str], str] = {
    ("OnPolicyRunner", "_configure_multi_gpu"): "overridden: CPU (gloo) multi-process runs, and "
    "a process group that train.py joined before the runner exists",
    ("OnPolicyRunner", "is_distributed"): "set by the override, as rsl-rl's own sets it",
    ("OnPolicyRunner", "gpu_world_size"): "set by the override; steps per iteration",
    ("OnPolicyRunner", "gpu_global_rank"): "set by the override; the saving rank",
    ("OnPolicyRunner", "gpu_local_rank"): "set by the override",
    ("OnPolicyRunner", "iteration_callbacks"): "the health check and the checkpoint schedule "
    "after each iteration",
    ("OnPolicyRunner", "current_learning_iteration"): "checkpoint numbers and resume",
    ("OnPolicyRunner", "logger"): "replaced by OlafLogger",
    ("Logger", "init_logging_writer"): "extended: its console output to train.log, and "
    "TensorBoard's purge_step on a resume",
    ("Logger", "writer"): "reopened with purge_step; closed when training stops",
    ("Logger", "log_dir"): "where the reopened writer writes",
    ("Logger", "ep_extras"): "the episode metrics of the progress line",
    ("Logger", "step_buffers"): "the mean return of the progress line",
    ("Logger", "length_buffer"): "the mean episode length of the progress line",
    ("Logger", "tot_time"): "the progress line's ETA",
    ("Logger", "git_status_repos"): "the diff of this repository, not rsl-rl's, kept in the run",
}


class StopTraining(Exception):
    """Raised at the end of an iteration after Ctrl-C / SIGTERM (all ranks at the same one)."""


@dataclass
class Dist:
    """This process's place in a torchrun job (world_size 1: a plain run)."""

    rank: int = 0
    local_rank: int = 0
    world_size: int = 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def resolve_device(device: str) -> str:
    """'auto' -> cuda:0 or cpu; a CUDA device without a GPU is a one-line error."""
    if device == "auto":
        return "cuda:0" if torch.cuda.is_available() else "cpu"
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"device={device} but no CUDA GPU is visible (use device=cpu or auto)")
    if device != "cpu" and not device.startswith("cuda"):
        raise ConfigError(f"device={device}: expected auto, cpu, cuda or cuda:<index>")
    return device


def init_distributed(device: str) -> tuple[Dist, str]:
    """Join the torchrun job if there is one: NCCL on ``cuda:<local rank>``, gloo on the CPU."""
    d = Dist(
        int(os.getenv("RANK", "0")),
        int(os.getenv("LOCAL_RANK", "0")),
        int(os.getenv("WORLD_SIZE", "1")),
    )
    device = resolve_device(device)
    if d.world_size == 1:
        return d, device
    if device.startswith("cuda"):
        device = f"cuda:{d.local_rank}"
        torch.cuda.set_device(d.local_rank)
        backend = "nccl"
    else:
        backend = "gloo"
    if not dist.is_initialized():
        dist.init_process_group(backend=backend, rank=d.rank, world_size=d.world_size)
    return d, device


class OlafLogger(Logger):
    """rsl-rl's tensorboard logging, with its console block moved to a file and a short line."""

    stop_requested = False

    def __init__(self, *args, log_file: Path | None = None, task: str = "", **kwargs):
        super().__init__(*args, **kwargs)
        self.log_file = log_file
        self.task = task

    def to_file(self, text: str) -> None:
        if self.log_file is not None and text:
            with open(self.log_file, "a") as f:
                f.write(text)

    purge_step: int | None = None  # a resume: the first iteration that is logged again
    writer: Any  # rsl-rl's log writer (a SummaryWriter for tensorboard) or None; rsl-rl sets it

    def init_logging_writer(self) -> None:
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            super().init_logging_writer()
        self.to_file(buf.getvalue())
        from torch.utils.tensorboard import SummaryWriter

        if self.purge_step is not None and isinstance(self.writer, SummaryWriter):
            # Iterations logged after the checkpoint (a run killed between saves) are dropped
            # from TensorBoard's view, so that the curve does not hold them twice.
            self.writer.close()
            self.writer = SummaryWriter(self.log_dir, flush_secs=10, purge_step=self.purge_step)

    def log(
        self, it, start_it, total_it, collect_time, learn_time, loss_dict, stats_dict, **kw
    ) -> None:
        if self.writer is not None:
            track = _mean_of(self.ep_extras, "Metrics/tracking_error_deg")
            neck = _mean_of(self.ep_extras, "Temperature/neck_max")
            vel = _mean_of(self.ep_extras, "Metrics/velocity_error_mps")
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                super().log(
                    it, start_it, total_it, collect_time, learn_time, loss_dict, stats_dict, **kw
                )
            self.to_file(buf.getvalue())
            steps = self.cfg["num_steps_per_env"] * self.num_envs * self.gpu_world_size
            rewards = self.step_buffers.get("Training/mean_reward")
            done = it + 1 - start_it
            print(
                progress_line(
                    task=self.task,
                    it=it + 1,
                    total=total_it,
                    steps_per_s=steps / max(collect_time + learn_time, 1e-9),
                    mean_return=statistics.mean(rewards) if rewards else math.nan,
                    mean_length=statistics.mean(self.length_buffer)
                    if self.length_buffer
                    else math.nan,
                    tracking_deg=track,
                    velocity_err=vel,
                    neck_max=neck,
                    lr=stats_dict.get("Optimizer/learning_rate", math.nan),
                    eta_s=self.tot_time / done * (total_it - it - 1),
                ),
                flush=True,
            )
        if self._stop_everywhere():
            raise StopTraining(it)

    def _stop_everywhere(self) -> bool:
        """Ctrl-C on any rank stops all ranks after the same iteration (collectives stay paired)."""
        stop = OlafLogger.stop_requested
        if not dist.is_initialized():
            return stop
        flag = torch.tensor([1.0 if stop else 0.0], device=self.device)
        dist.all_reduce(flag, op=dist.ReduceOp.MAX)
        return bool(flag.item() > 0)


def check_simulator_health(runner, it: int, loss_dict: dict, stats_dict: dict) -> None:
    """rsl-rl iteration callback: the environment's overflow check (raises
    SimulationOverflowError), at the iteration boundary, which syncs for logging anyway."""
    check = getattr(runner.env, "check_health", None)
    if check is not None:
        check()


def save_on_schedule(runner, it: int, loss_dict: dict, stats_dict: dict) -> None:
    """rsl-rl iteration callback: the checkpoint after every ``save_interval`` iterations done.
    rsl-rl's own call comes after 0-based iterations 0, 500, ... (1, 501, ... done), which
    ``OlafRunner.save`` turns down so that the files are model_500, model_1000, ...; this is
    the call that writes them (a run that dies keeps the last one)."""
    runner.save()


def iterations_logged(run_dir: Path) -> int:
    """Iterations a run's train.log records (rsl-rl's block per iteration), resumes included."""
    log = Path(run_dir) / "train.log"
    if not log.exists():
        return 0
    found = re.findall(r"Learning iteration (\d+)/", log.read_text(errors="replace"))
    return int(found[-1]) + 1 if found else 0


def _mean_of(extras: list[dict], key: str) -> float:
    vals = [float(e[key]) for e in extras if key in e]
    return sum(vals) / len(vals) if vals else math.nan


def progress_line(
    *,
    task,
    it,
    total,
    steps_per_s,
    mean_return,
    mean_length,
    tracking_deg,
    neck_max,
    lr,
    eta_s,
    velocity_err=math.nan,
):
    """One line per iteration: what a person watching a run wants to see (the torso velocity
    error says whether a walking policy walks: near the command's size while it stands)."""

    def num(x, spec):
        return "-" if x != x else format(x, spec)  # NaN: no episode finished yet

    eta = datetime.timedelta(seconds=int(eta_s)) if eta_s == eta_s else "-"
    return (
        f"[{task}] it {it}/{total} | {steps_per_s:,.0f} steps/s | return {num(mean_return, '.2f')}"
        f" | ep len {num(mean_length, '.0f')} | track err {num(tracking_deg, '.2f')} deg"
        f" | vel err {num(velocity_err, '.2f')} m/s | neck max {num(neck_max, '.1f')} C"
        f" | lr {lr:.1e} | ETA {eta}"
    )


class OlafRunner(OnPolicyRunner):
    def __init__(self, env, cfg: TrainCfg, log_dir: Path | None, device: str, infos: dict):
        self.infos = infos
        self.log_path = Path(log_dir) if log_dir is not None else None
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):  # rsl-rl prints its models and obs groups
            super().__init__(
                env, rsl_rl_dict(cfg), log_dir=str(log_dir) if log_dir else None, device=device
            )
        log_file = self.log_path / "train.log" if self.log_path is not None else None
        self.logger = OlafLogger(
            log_dir=str(log_dir) if log_dir else None,
            cfg=self.cfg,
            env_cfg=self.env.cfg,
            num_envs=self.env.num_envs,
            is_distributed=self.is_distributed,
            gpu_world_size=self.gpu_world_size,
            gpu_global_rank=self.gpu_global_rank,
            device=self.device,
            log_file=log_file,
            task=infos.get("task", ""),
        )
        self.logger.to_file(buf.getvalue())
        self.iteration_callbacks += [check_simulator_health, save_on_schedule]
        # The run keeps the diff of the code it ran (rsl-rl's own install is no repository of
        # ours; an installed wheel has none).
        self.logger.git_status_repos = [str(SOURCE_TREE)] if SOURCE_TREE is not None else []

    # rsl-rl calls _configure_multi_gpu from its __init__; same result, but CPU/gloo allowed and
    # the process group may already exist (train.py joins it early to know its rank).
    def _configure_multi_gpu(self) -> None:
        self.gpu_world_size = int(os.getenv("WORLD_SIZE", "1"))
        self.is_distributed = self.gpu_world_size > 1
        self.gpu_local_rank = int(os.getenv("LOCAL_RANK", "0"))
        self.gpu_global_rank = int(os.getenv("RANK", "0"))
        if not self.is_distributed:
            self.gpu_local_rank = self.gpu_global_rank = 0
            self.cfg["multi_gpu"] = None
            return
        self.cfg["multi_gpu"] = {
            "global_rank": self.gpu_global_rank,
            "local_rank": self.gpu_local_rank,
            "world_size": self.gpu_world_size,
        }
        init_distributed(self.device)

    def save(
        self, path: str | None = None, infos: dict | None = None, force: bool = False
    ) -> Path | None:
        """Write ``model_<iterations done>.pt`` atomically (rank 0 only; ``path`` is ignored).

        rsl-rl asks after 0-based iteration ``it`` when ``it % save_interval == 0``; we keep
        multiples of ``save_interval`` iterations done (model_500, model_1000, ...) and the
        last one, so the numbers in the docs and the intervals mean what they say.
        """
        if self.log_path is None or self.current_learning_iteration is None:
            return None
        done = self.current_learning_iteration + 1
        out = self.log_path / f"model_{done}.pt"
        if done == getattr(self, "_saved_done", None):  # written after this iteration already
            return out
        due = done % self.cfg["save_interval"] == 0 or done == getattr(self, "_last_done", None)
        if not (due or force):
            return None
        data = self.alg.save()
        data["iter"] = self.current_learning_iteration  # rsl-rl's 0-based index of the last one
        data["infos"] = {**self.infos, **self.run_record(), **(infos or {})}
        saved = save_atomic(data, out)
        self._saved_done = done
        return saved

    def load_state(self, data: dict) -> None:
        """Resume from a loaded checkpoint dict: weights, normalizers, optimizer, iteration."""
        self.alg.load(data, None, strict=True)
        self.current_learning_iteration = int(data["iter"])
        self.logger.purge_step = int(data["iter"]) + 1
        self._wall_before = float(data["infos"].get("train_wall_s", 0.0))
        self._devices_before = list(data["infos"].get("train_devices", []))
        self._iterations_before = int(data["iter"]) + 1
        self._steps_before = recorded_env_steps(data)

    def run_record(self) -> dict:
        """Training wall time and environment steps (resumes and all ranks included) and the
        devices it ran on, for the record: a run may go on at other world counts (a CPU start
        continued on a GPU) or on several GPUs, so steps are summed session by session."""
        dev = torch.device(self.device)
        name = torch.cuda.get_device_name(dev) if dev.type == "cuda" else "cpu"
        name = f"{self.gpu_world_size} x {name}" if self.gpu_world_size > 1 else name
        devices = getattr(self, "_devices_before", [])
        started = getattr(self, "_started", None)
        wall = getattr(self, "_wall_before", 0.0)
        this_session = self.iterations_done - getattr(self, "_iterations_before", 0)
        per_iteration = self.cfg["num_steps_per_env"] * self.env.num_envs * self.gpu_world_size
        return {
            "train_wall_s": wall + (time.time() - started if started else 0.0),
            "train_env_steps": getattr(self, "_steps_before", 0) + this_session * per_iteration,
            "train_devices": devices if devices[-1:] == [name] else [*devices, name],
        }

    def ranks_agree(self) -> bool:
        """Multi-process runs: every rank holds the same actor weights (gradients were averaged)."""
        if not dist.is_initialized():
            return True
        flat = torch.cat([p.detach().reshape(-1) for p in self.alg.get_policy().parameters()])
        mine = torch.stack([flat.double().sum(), flat.double().square().sum()])
        allv = [torch.zeros_like(mine) for _ in range(dist.get_world_size())]
        dist.all_gather(allv, mine)
        return all(torch.allclose(v, allv[0], rtol=1e-9, atol=0.0) for v in allv)

    @property
    def iterations_done(self) -> int:
        return 0 if self.current_learning_iteration is None else self.current_learning_iteration + 1

    def train(self, total_iterations: int, init_at_random_ep_len: bool = True) -> str:
        """Run until ``total_iterations`` are done; returns 'done' or 'stopped' (Ctrl-C)."""
        remaining = total_iterations - self.iterations_done
        if remaining <= 0:
            return "done"
        self._last_done = total_iterations
        self._started = time.time()
        OlafLogger.stop_requested = False
        previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

        def request_stop(signum, frame):
            if OlafLogger.stop_requested:
                # A second Ctrl-C aborts at once. A SIGTERM after it does not: torchrun sends one
                # to its workers when it is interrupted itself, and they should still save.
                if signum == signal.SIGINT:
                    raise KeyboardInterrupt
                return
            OlafLogger.stop_requested = True
            if self.gpu_global_rank == 0:
                print(
                    f"\n{signal.Signals(signum).name}: finishing this iteration, then saving "
                    "(press Ctrl-C again to abort without saving)",
                    flush=True,
                )

        for s in previous:
            signal.signal(s, request_stop)
        try:
            # A resumed run starts fresh worlds too: spread their time-outs again.
            self.learn(remaining, init_at_random_ep_len=init_at_random_ep_len)
            return "done"
        except StopTraining:
            self.save(force=True)
            return "stopped"
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)
            if self.logger.writer is not None:
                self.logger.writer.close()

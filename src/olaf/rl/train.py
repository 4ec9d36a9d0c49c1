"""``python train.py task=olaf_walk [key=value ...]``: PPO on an Olaf task with rsl-rl.

Keys of the train config (``olaf.train_cfg.TrainCfg``: ``task``, ``seed``, ``device``,
``run_name``, ``log_root``, ``resume`` and the sections ``ppo.``, ``actor.``, ``critic.``,
``runner.``, ``pretrain.``) go there; every other key addresses the task config
(``sim.num_envs=64``, ``rewards.impact_reduction.weight=0``). A resumed run starts from the
configs stored with its checkpoint; the command line's keys apply on top.
"""

from __future__ import annotations

import dataclasses
import difflib
import os
import sys
import time
from pathlib import Path
from typing import overload

os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")  # rsl-rl imports GitPython

from olaf.config import (
    ConfigError,
    apply_overrides,
    from_dict,
    parse_cli,
    parse_override,
    save_yaml,
    to_dict,
)
from olaf.env import OlafEnv
from olaf.files import WriteError, as_write_error, make_dir
from olaf.paths import SOURCE_TREE
from olaf.reference.library import GeneratorError
from olaf.rl.checkpoint import (
    CheckpointError,
    check_compatible,
    checkpoint_infos,
    load_checkpoint,
    newest_checkpoint,
    run_dir_of,
)
from olaf.rl.pretrain import pretrain_on_reference
from olaf.rl.runner import OlafRunner, init_distributed, iterations_logged
from olaf.rl.vecenv import OlafVecEnv
from olaf.sim import default_device
from olaf.tasks import TaskCfg, available_tasks, for_device, load_task, stored_task
from olaf.train_cfg import GPU_MAX_ITERATIONS, TrainCfg, max_iterations

TRAIN_KEYS = tuple(f.name for f in dataclasses.fields(TrainCfg))
TASK_KEYS = tuple(f.name for f in dataclasses.fields(TaskCfg))

PHYSICS = {"warp": "MuJoCo-Warp", "mujoco": "C MuJoCo"}


def split_overrides(overrides: list[str]) -> tuple[list[str], list[str]]:
    """(train overrides, task overrides) by the first key segment; unknown ones say so."""
    train, task = [], []
    for item in overrides:
        key, _ = parse_override(item)
        head = key.split(".")[0]
        if head in TRAIN_KEYS:
            train.append(item)
        elif head in TASK_KEYS:
            task.append(item)
        else:
            close = difflib.get_close_matches(head, TRAIN_KEYS + TASK_KEYS, n=3)
            hint = (
                f"did you mean: {', '.join(close)}?"
                if close
                else f"train keys: {', '.join(TRAIN_KEYS)}"
            )
            raise ConfigError(f"unknown key '{key}' ({hint})")
    return train, task


def resolve_configs(overrides: list[str]) -> tuple[TaskCfg, TrainCfg, tuple[Path, dict] | None]:
    """The task and train configs of this run, and the checkpoint it resumes from (if any)."""
    train_ov, task_ov = split_overrides(overrides)
    cli_train = apply_overrides(TrainCfg(), train_ov)
    if not cli_train.resume:
        return load_task(cli_train.task, task_ov), cli_train, None
    ckpt, data = load_checkpoint(cli_train.resume)
    if "training" in data["infos"]:
        raise CheckpointError(
            f"{ckpt} is a shipped policy (actor only, no critic or optimizer) and cannot be "
            f"resumed; resume the run it came from (runs/{data['infos']['task']}/"
            f"{data['infos']['training']['run']})"
        )
    saved = data["infos"]["config"]
    asked = [parse_override(o)[1] for o in train_ov if parse_override(o)[0] == "task"]
    if asked and asked[-1] != data["infos"]["task"]:
        raise CheckpointError(
            f"{ckpt.name} was trained on task '{data['infos']['task']}', not '{asked[-1]}' "
            "(drop task= to resume it)"
        )
    stored = stored_task(saved["task"], ckpt.name)  # from older versions of the code too
    try:
        train = apply_overrides(on_this_machine(from_dict(TrainCfg, saved["train"])), train_ov)
        task = apply_overrides(on_this_machine(stored), task_ov)
    except ConfigError as e:
        raise ConfigError(f"config stored in {ckpt.name} does not fit this code: {e}") from None
    return task, dataclasses.replace(train, resume=str(ckpt)), (ckpt, data)


@overload
def on_this_machine(cfg: TrainCfg) -> TrainCfg: ...
@overload
def on_this_machine(cfg: TaskCfg) -> TaskCfg: ...
def on_this_machine(cfg: TrainCfg | TaskCfg) -> TrainCfg | TaskCfg:
    """A stored config with its device back at "auto": a run records the device it was started
    on (a resolved "cpu" or "cuda:0"), but where it continues is this machine's, so a run begun
    on a laptop goes on on the GPU (and back); ``device=`` / ``sim.device=`` still choose. A
    GPU run's recorded step (``sim.cuda_graph``) is off where this machine has no GPU."""
    if isinstance(cfg, TrainCfg):
        return dataclasses.replace(cfg, device="auto")
    cfg = for_device(cfg, default_device())
    return dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, device="auto"))


def train_command() -> str:
    """How this user starts training: the script in a checkout, the console script otherwise."""
    return "python train.py" if SOURCE_TREE is not None else "olaf-train"


def play_command() -> str:
    return "python play.py" if SOURCE_TREE is not None else "olaf-play"


def new_run_dir(train: TrainCfg, task: str) -> Path:
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    name = f"{stamp}_{train.run_name}" if train.run_name else stamp
    path = Path(train.log_root) / task / name
    suffix = 1
    while path.exists():  # two runs in the same second
        path = path.with_name(f"{name}_{suffix}")
        suffix += 1
    make_dir(path, exist_ok=False)
    return path


def flat_keys(cfg, prefix: str = "") -> list[tuple[str, object]]:
    """[(dotted key, default)] of a config, for --help."""
    out = []
    for key, value in to_dict(cfg).items():
        if isinstance(value, dict):
            out += flat_keys(getattr(cfg, key), f"{prefix}{key}.")
        else:
            out.append((f"{prefix}{key}", value))
    return out


def help_text() -> str:
    keys = "\n".join(f"  {k}={v}" for k, v in flat_keys(TrainCfg()))
    return (
        "usage: python train.py task=<task> [dotted.key=value ...]\n"
        f"tasks: {', '.join(available_tasks())}\n\n{__doc__.strip()}\n\n"
        f"train keys (defaults):\n{keys}\n\n"
        "task keys: see envs/<task>.yaml, envs/common.yaml and rewards/*.yaml; docs/training.md"
    )


def main(argv: list[str]) -> int:
    positional, overrides = parse_cli(argv)
    if {"-h", "--help"} & set(positional):
        print(help_text())
        return 0
    if positional:
        raise ConfigError(
            f"unexpected argument '{positional[0]}' "
            "(train.py takes key=value only, e.g. task=olaf_walk)"
        )
    task_cfg, train, resume = resolve_configs(overrides)
    if resume is not None:
        done, total = int(resume[1]["iter"]) + 1, train.runner.max_iterations
        if total is not None and done >= total:
            print(
                f"[{task_cfg.name}] nothing to do: {resume[0]} has {done} of "
                f"runner.max_iterations={total} iterations"
            )
            return 0

    import torch

    dist_info, device = init_distributed(train.device)
    main_rank = dist_info.is_main
    small_cpu_run = device == "cpu" and train.runner.max_iterations is None
    iterations = max_iterations(train, "cpu" if device == "cpu" else "cuda")
    train = dataclasses.replace(
        train, device=device, runner=dataclasses.replace(train.runner, max_iterations=iterations)
    )
    seed = train.seed + dist_info.rank
    task_cfg = dataclasses.replace(
        task_cfg, sim=dataclasses.replace(task_cfg.sim, seed=seed, device=device)
    )

    # No overflow check inside the step (a host sync): the runner checks once per iteration.
    env = OlafEnv(task_cfg, device=device, health_check_every=0)
    if main_rank:
        where = f"{dist_info.world_size} processes x " if dist_info.world_size > 1 else ""
        print(
            f"[{task_cfg.name}] {where}{env.num_envs} worlds on {device} "
            f"({PHYSICS[env.sim.backend]}), "
            f"{iterations} iterations, seed {train.seed}"
        )
        if small_cpu_run:
            print(
                f"[{task_cfg.name}] no GPU: small CPU defaults "
                f"(sim.num_envs_cpu={task_cfg.sim.num_envs_cpu}, "
                f"runner.cpu_max_iterations={train.runner.cpu_max_iterations}); the paper's run is "
                f"{task_cfg.sim.num_envs} worlds x {GPU_MAX_ITERATIONS} iterations on a GPU"
            )
    infos = checkpoint_infos(env, task_cfg, train)
    if resume is not None:
        check_compatible(resume[0], resume[1], task_cfg.name, infos["obs_layout"], env.num_actions)
        newest = newest_checkpoint(run_dir_of(resume[0]))
        if newest is not None and newest.resolve() != resume[0].resolve():
            # resuming an older checkpoint in place would overwrite the later ones
            raise CheckpointError(
                f"{resume[0].name} is not the newest checkpoint of its run ({newest.name} is); "
                "resume that, or copy the older one into a new directory first"
            )

    run_dir: Path | None = None  # the main rank's
    if main_rank:
        run_dir = run_dir_of(resume[0]) if resume else new_run_dir(train, task_cfg.name)

    torch.manual_seed(seed)
    runner = OlafRunner(OlafVecEnv(env), train, run_dir, device, infos)
    if resume is not None:
        try:
            runner.load_state(resume[1])
        except (RuntimeError, KeyError, ValueError) as e:
            msg = " ".join(str(e).split())[:100]
            raise CheckpointError(
                f"{resume[0].name} does not fit the configured networks (actor/critic "
                f"hidden_dims or activation differ from the checkpoint's): {msg}"
            ) from None
        if main_rank:
            print(
                f"[{task_cfg.name}] resuming {resume[0]} after iteration {runner.iterations_done}"
            )
            assert run_dir is not None
            lost = iterations_logged(run_dir) - runner.iterations_done
            if lost > 0:
                print(
                    f"[{task_cfg.name}] the run had logged {lost} iteration(s) past this "
                    "checkpoint (stopped between saves): they are lost, and TensorBoard drops "
                    "them from the curves"
                )
    elif train.pretrain.enabled:
        stats = pretrain_on_reference(runner, train.pretrain, task_cfg.name, verbose=main_rank)
        if main_rank:
            print(stats.line(task_cfg.name), flush=True)
            infos["pretrain"] = dataclasses.asdict(stats)
    if main_rank:  # written once a resumed checkpoint is known to fit
        assert run_dir is not None
        save_yaml({"task": task_cfg, "train": train}, run_dir / "config.yaml")
        print(
            f"[{task_cfg.name}] run directory {run_dir} (tensorboard --logdir {run_dir.parent})",
            flush=True,
        )

    t0 = time.time()
    outcome = runner.train(iterations, init_at_random_ep_len=train.runner.init_at_random_ep_len)
    if dist_info.world_size > 1:
        agree = runner.ranks_agree()
        if main_rank:
            state = (
                "hold the same policy weights"
                if agree
                else "DIFFER in their policy weights (a bug)"
            )
            print(f"[{task_cfg.name}] all {dist_info.world_size} ranks {state}")
    if main_rank:
        assert run_dir is not None
        ckpt = newest_checkpoint(run_dir)
        verb = "stopped" if outcome == "stopped" else "finished"
        print(
            f"[{task_cfg.name}] {verb} after iteration {runner.iterations_done}/{iterations} "
            f"({time.time() - t0:.0f} s); checkpoint {ckpt}"
        )
        if outcome == "stopped":
            print(f"[{task_cfg.name}] continue with: {train_command()} resume={run_dir}")
        print(f"[{task_cfg.name}] watch it: {play_command()} {run_dir}")
    env.close()
    if dist_info.world_size > 1:
        import torch.distributed as dist

        dist.destroy_process_group()
    return 0


def cli(argv: list[str] | None = None) -> int:
    """Entry point: configuration and checkpoint problems are one line and exit status 2."""
    try:
        return main(sys.argv[1:] if argv is None else argv)
    except (ConfigError, CheckpointError, GeneratorError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (WriteError, OSError) as e:  # a full disk or a read-only folder
        if (fault := as_write_error(e)) is None:
            raise
        print(f"error: {fault}; free space or set log_root=, then resume the run", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("aborted (nothing saved since the last checkpoint)", file=sys.stderr)
        return 130

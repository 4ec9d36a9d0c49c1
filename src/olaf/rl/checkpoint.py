"""Checkpoints: atomic writes, metadata, and loading with one-line errors.

A checkpoint is rsl-rl's dict (actor and critic state with their normalizers, optimizer,
``iter``) whose ``infos`` entry says what it was trained on: the task name, the resolved task
and train configs, the observation layout and its hash, and the code revision. Loading checks
the file, the task and the layout before any weights are touched.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
from pathlib import Path
from typing import Any

import torch

from olaf.config import apply_overrides, parse_override, to_dict
from olaf.files import atomic_path
from olaf.paths import POLICY_DIR, SOURCE_TREE
from olaf.tasks import available_tasks, stored_task

CHECKPOINT = re.compile(r"model_(\d+)\.pt$")
FORMAT = "olaf-rl-checkpoint-1"


class CheckpointError(ValueError):
    """A missing, unreadable or incompatible checkpoint (one line)."""


def obs_layout(env) -> dict[str, list[list]]:
    """{group: [[term, size], ...]}: what each observation entry means, in order."""
    return {
        g: [[name, int(n)] for name, n in terms] for g, terms in env.observations.layout.items()
    }


def layout_hash(layout: dict, num_actions: int) -> str:
    text = json.dumps({"obs": layout, "num_actions": int(num_actions)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def code_revision() -> str:
    """``git describe``-like: commit, plus ``-dirty`` when tracked files differ from it."""
    if SOURCE_TREE is None:  # an installed wheel
        from importlib.metadata import version

        return f"olaf-rl {version('olaf-rl')}"
    try:
        run: dict[str, Any] = dict(cwd=SOURCE_TREE, capture_output=True, text=True, timeout=10)
        head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], **run)
        if head.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "diff", "--quiet", "HEAD", "--"], **run).returncode != 0
        return head.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def checkpoint_infos(env, task_cfg, train_cfg) -> dict:
    """What a checkpoint says about itself (all plain data, JSON-serializable)."""
    robot = env.robot
    params = robot.actuator_params("backbone")
    layout = obs_layout(env)
    return {
        "format": FORMAT,
        "task": task_cfg.name,
        "kind": task_cfg.kind,
        "config": {"task": to_dict(task_cfg), "train": to_dict(train_cfg)},
        "obs_layout": layout,
        "layout_hash": layout_hash(layout, env.num_actions),
        "num_actions": int(env.num_actions),
        "num_envs": int(env.num_envs),  # per process: the CPU default differs from sim.num_envs
        "code_revision": code_revision(),
        "robot": {
            "dt": float(env.dt),
            "joint_names": list(robot.groups["backbone"]),
            "default_joint_pos": env.q_default.tolist(),
            "action_scale": env.action_scale.tolist(),
            "kp": [float(x) for x in params["kp"]],
            "kd": [float(x) for x in params["kd"]],
            "tau_max": [float(x) for x in params["tau_max"]],
            "command_names": list(env.commands.names),
        },
    }


def save_atomic(obj, path: str | Path) -> Path:
    """torch.save to a temporary file, flushed to disk, then rename: neither a crash nor a power
    cut leaves half a checkpoint under the final name."""
    path = Path(path)
    with atomic_path(path, runtime_errors=True) as tmp, open(tmp, "wb") as f:
        torch.save(obj, f)
        f.flush()
        os.fsync(f.fileno())
    return path


def newest_checkpoint(run_dir: Path) -> Path | None:
    found = [
        (int(m.group(1)), p) for p in run_dir.glob("model_*.pt") if (m := CHECKPOINT.search(p.name))
    ]
    return max(found)[1] if found else None


def resolve_checkpoint(path: str | Path) -> Path:
    """A checkpoint file, a run directory (its newest ``model_<n>.pt``), or a task name: the
    policy shipped for it in ``policies/``."""
    p = Path(path).expanduser()
    # a bare task name, unless it names a file or a run directory here (a folder of that name
    # without checkpoints, e.g. runs/<task> itself when run from runs/, does not count)
    here = p.is_file() or (p.is_dir() and newest_checkpoint(p) is not None)
    if not here and not p.suffix and len(p.parts) == 1:
        if str(path) in available_tasks():
            shipped = POLICY_DIR / f"{path}.pt"
            if not shipped.exists():
                raise CheckpointError(
                    f"no policy shipped for {path} in {POLICY_DIR} (train one: python train.py "
                    f"task={path}, then pass its run directory)"
                )
            return shipped
    if p.is_dir():
        ckpt = newest_checkpoint(p)
        if ckpt is None:
            raise CheckpointError(f"no checkpoint (model_<n>.pt) in run directory {p}")
        return ckpt
    if not p.exists():
        raise CheckpointError(f"checkpoint not found: {p}")
    return p


def run_dir_of(ckpt: Path) -> Path:
    return ckpt.resolve().parent


def load_checkpoint(path: str | Path, map_location="cpu") -> tuple[Path, dict]:
    """(file, checkpoint dict); a corrupt or foreign file is a CheckpointError."""
    ckpt = resolve_checkpoint(path)
    if ckpt.suffix == ".onnx":
        sibling = ckpt.with_suffix(".pt")
        instead = (
            f"its checkpoint {sibling}" if sibling.exists() else "its checkpoint (model_<n>.pt)"
        )
        raise CheckpointError(
            f"{ckpt} is an ONNX export, which this does not run: give {instead}, or run the "
            f"export in the deployment loop (python -m olaf.runtime {ckpt})"
        )
    try:
        data = torch.load(ckpt, map_location=map_location, weights_only=False)
    except Exception as e:  # torch raises many kinds (zip, pickle, EOF) for a damaged file
        reason = " ".join(str(e).split())[:120] or type(e).__name__
        raise CheckpointError(
            f"cannot read checkpoint {ckpt} (corrupt or not a torch file): {reason}"
        ) from None
    infos = data.get("infos") if isinstance(data, dict) else None
    if (
        not isinstance(infos, dict)
        or infos.get("format") != FORMAT
        or "actor_state_dict" not in data
    ):
        raise CheckpointError(
            f"{ckpt} is not an Olaf RL checkpoint (no actor state or Olaf metadata)"
        )
    return ckpt, data


def recorded_env_steps(data: dict) -> int:
    """The environment steps a checkpoint's run took, all sessions and ranks: the run record's
    count (``OlafRunner.run_record``) or, for a checkpoint written before the record kept one,
    its iterations at the world count it was saved with."""
    infos = data["infos"]
    if "train_env_steps" in infos:
        return int(infos["train_env_steps"])
    cfg = infos["config"]
    num_envs = int(infos.get("num_envs", cfg["task"]["sim"]["num_envs"]))
    return (int(data["iter"]) + 1) * int(cfg["train"]["runner"]["num_steps_per_env"]) * num_envs


def without_optimizer_moments(data: dict) -> dict:
    """A training checkpoint without the optimizer's per-parameter state (Adam's two running
    averages: two thirds of the file), its settings (the learning rate the adaptive schedule
    reached) kept. It still resumes: Adam re-estimates the moments from the next update on,
    as at the start of a run. For carrying runs where bytes are scarce
    (scripts/gpu_carry_run.py)."""
    opt = data.get("optimizer_state_dict")
    if opt is None:
        raise ValueError("not a training checkpoint (no optimizer state): nothing to resume")
    return {**data, "optimizer_state_dict": {**opt, "state": {}}}


def check_compatible(ckpt: Path, data: dict, task: str, layout: dict, num_actions: int) -> None:
    """The checkpoint must come from the same task and observation/action layout."""
    infos = data["infos"]
    if infos["task"] != task:
        raise CheckpointError(
            f"{ckpt.name} was trained on task '{infos['task']}', not '{task}' "
            "(drop task= or pick a checkpoint of that task)"
        )
    if infos["layout_hash"] != layout_hash(layout, num_actions):
        raise CheckpointError(
            f"{ckpt.name} has a different observation layout: "
            f"{layout_diff(infos['obs_layout'], layout)}"
        )


def layout_diff(old: dict, new: dict) -> str:
    """The first difference between two layouts, in words."""
    for group in sorted(set(old) | set(new)):
        a, b = old.get(group), new.get(group)
        if a is None or b is None:
            return f"group '{group}' only in the {'environment' if a is None else 'checkpoint'}"
        for i in range(max(len(a), len(b))):
            ta = tuple(a[i]) if i < len(a) else None
            tb = tuple(b[i]) if i < len(b) else None
            if ta != tb:
                return f"{group} entry {i}: checkpoint {fmt(ta)}, environment {fmt(tb)}"
    return "same terms, different action size"


def fmt(term) -> str:
    return "nothing" if term is None else f"{term[0]}[{term[1]}]"


def task_config(data: dict, overrides: list[str]):
    """The trained task config with play's overrides (``task=`` must name the trained task)."""
    infos, task_ov = data["infos"], []
    for item in overrides:
        key, value = parse_override(item)
        if key == "task":
            if value != infos["task"]:
                raise CheckpointError(
                    f"checkpoint was trained on task '{infos['task']}', not '{value}'"
                )
        else:
            task_ov.append(item)
    return apply_overrides(stored_task(infos["config"]["task"]), task_ov)


def is_shipped(data: dict) -> bool:
    """A policy from ``python -m olaf.rl.ship`` (actor only, exports beside it)."""
    return "training" in data["infos"]

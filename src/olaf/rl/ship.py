"""Ship a trained policy with the code: ``python -m olaf.rl.ship <checkpoint or run dir>``.

Writes, under ``policies/`` (``--out``):

- ``<task>.pt``: the actor and its observation normalizer only (no critic, no optimizer), with
  the checkpoint's metadata (task and train configs, observation layout, code revision) and a
  ``training`` record (iterations, environment steps, wall time, GPU, the run directory);
  ``play.py``, the runtime and ``olaf.eval`` load it like any checkpoint;
- ``<task>.onnx`` and ``<task>.json``: the exported policy (dynamic batch, normalizer folded
  in) and its metadata, checked against the torch actor (TorchScript is one
  ``python play.py policies/<task>.pt --export-only`` away; it is not shipped, to keep the
  repository small);
- ``docs/figures/learning_curve_<task>.png`` (``--figures``) from the run's tensorboard log up to
  the shipped checkpoint, and the curve's numbers as ``<task>_curve.json`` beside the policy.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
from pathlib import Path

os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")


from olaf.paths import POLICY_DIR, REPO_ROOT
from olaf.rl.checkpoint import (
    CheckpointError,
    load_checkpoint,
    recorded_env_steps,
    run_dir_of,
    save_atomic,
)
from olaf.rl.export import actor_from_checkpoint
from olaf.rl.play import export_and_check

CURVE_TAGS = {  # tensorboard tag -> name in the curve file
    "Training/mean_reward": "mean_return",
    "Training/mean_episode_length": "mean_episode_length",
    "Metrics/tracking_error_deg": "tracking_error_deg",
    "Metrics/velocity_error_mps": "velocity_error_mps",
    "Temperature/neck_max": "neck_max_C",
    "Performance/steps_per_second": "steps_per_s",
}


def actor_only(data: dict) -> dict:
    """The checkpoint without what only training needs (critic, optimizer)."""
    keep = ("actor_state_dict", "iter", "infos")
    return {k: data[k] for k in keep if k in data}


def read_curve(run_dir: Path, last_iteration: int | None = None) -> dict[str, list]:
    """{name: [[iteration, value], ...]} from the run's tensorboard event files, up to and
    including ``last_iteration`` (a run trained on past the checkpoint it ships)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    acc.Reload()
    tags = set(acc.Tags().get("scalars", []))
    return {
        name: [
            [int(e.step), float(e.value)]
            for e in acc.Scalars(tag)
            if last_iteration is None or e.step <= last_iteration
        ]
        for tag, name in CURVE_TAGS.items()
        if tag in tags
    }


def plot_curve(curve: dict[str, list], task: str, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = ("mean_return", "mean_episode_length", "tracking_error_deg", "velocity_error_mps")
    names = [n for n in shown if n in curve]
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.2), squeeze=False)
    labels = {
        "mean_return": "mean return",
        "mean_episode_length": "mean episode length (steps)",
        "tracking_error_deg": "joint-tracking error (deg)",
        "velocity_error_mps": "torso velocity error (m/s)",
    }
    for ax, name in zip(axes[0], names, strict=True):
        it, v = zip(*curve[name], strict=True)
        ax.plot(it, v, lw=1.2)
        ax.set_xlabel("PPO iteration")
        ax.set_title(labels[name], fontsize=10)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{task}: learning curve", fontsize=11)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def ship(
    checkpoint: str | Path,
    out_dir: Path = POLICY_DIR,
    figures: Path | None = None,
    gpu: str = "",
    wall_s: float | None = None,
) -> dict[str, Path]:
    ckpt, data = load_checkpoint(checkpoint)
    infos = data["infos"]
    if "training" in infos:
        raise CheckpointError(
            f"{ckpt} is shipped already; ship the run it came from (runs/{infos['task']}/"
            f"{infos['training']['run']})"
        )
    task = infos["task"]
    run_dir = run_dir_of(ckpt)
    curve = read_curve(run_dir, last_iteration=int(data["iter"]))
    iterations = int(data["iter"]) + 1
    num_envs = infos.get("num_envs", infos["config"]["task"]["sim"]["num_envs"])
    record = {
        "iterations": iterations,
        "env_steps": recorded_env_steps(data),  # summed session by session
        "num_envs": num_envs,  # per process, in the last session
        "gpu": gpu or " + ".join(infos.get("train_devices", [])),
        "wall_s": wall_s if wall_s is not None else infos.get("train_wall_s"),
        "run": run_dir.name,
        "checkpoint": ckpt.name,
    }
    shipped = actor_only(data)
    shipped["infos"] = {**infos, "training": record}
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {"policy": save_atomic(shipped, out_dir / f"{task}.pt")}

    actor, obs = actor_from_checkpoint(shipped)
    tmp = out_dir / f".{task}_export"
    export_and_check(actor, shipped["infos"], tmp, obs)
    for src, dst in (("policy.onnx", ".onnx"), ("policy.json", ".json")):
        files[dst] = out_dir / f"{task}{dst}"
        shutil.move(tmp / src, files[dst])
    shutil.rmtree(tmp, ignore_errors=True)
    (out_dir / f"{task}_curve.json").write_text(json.dumps({"training": record, **curve}))
    files["curve"] = out_dir / f"{task}_curve.json"
    if figures is not None and curve:
        files["figure"] = plot_curve(curve, task, figures / f"learning_curve_{task}.png")
    return files


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m olaf.rl.ship", description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", help="model_<n>.pt or a run directory (its newest checkpoint)")
    ap.add_argument("--out", type=Path, default=POLICY_DIR, help="default: policies/")
    ap.add_argument("--figures", type=Path, default=REPO_ROOT / "docs" / "figures")
    ap.add_argument("--gpu", default="", help="the device, if not the checkpoint's record")
    ap.add_argument("--wall-s", type=float, default=None, help="likewise the wall time, s")
    args = ap.parse_args(argv)
    try:
        files = ship(args.checkpoint, args.out, args.figures, args.gpu, args.wall_s)
    except CheckpointError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for k, p in files.items():
        print(f"  {k:<8} {p}  ({p.stat().st_size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

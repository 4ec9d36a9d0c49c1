"""Pack training runs small enough to travel with the wheels to an offline GPU host.

    python scripts/gpu_carry_run.py runs/olaf_walk/<run> [runs/olaf_stand/<run> ...]

Writes ``.carry/runs/<task>/<run>/`` for each: the run's config, logs and git record, and its
newest checkpoint without the optimizer's moment estimates (Adam's two running averages, two
thirds of a checkpoint: 14.4 MB becomes 4.8 MB), keeping the learning rate the adaptive schedule
had reached. That way the training call carries the last ``.whl`` folder, the runs, the
reference library and the kernel cache (under the 64 MiB a call takes), right after the calls
that stash Warp's pieces, instead of needing one more that the host may not stay up for.
``scripts/gpu_session.sh train`` copies ``.carry/runs`` into ``runs/`` (never over a newer run
the host already has) and ``RESUME=1`` continues them. Adam re-estimates its moments from the
first update on, as at the start of a run; the KL-adaptive learning rate absorbs the first larger
steps.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import torch

from olaf.rl.checkpoint import newest_checkpoint, without_optimizer_moments

ROOT = Path(__file__).resolve().parent.parent
KEEP = ("config.yaml", "train.log", "git")  # and the TensorBoard files: the curve continues


def pack(run: Path, dest_root: Path) -> Path:
    run = run.resolve()
    if not run.is_relative_to(ROOT / "runs"):
        raise ValueError(f"{run}: not a run directory under {ROOT / 'runs'}")
    rel = run.relative_to(ROOT / "runs")
    dest = dest_root / "runs" / rel
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    for item in run.iterdir():
        if item.name in KEEP or item.name.startswith("events.out.tfevents"):
            (shutil.copytree if item.is_dir() else shutil.copy2)(item, dest / item.name)
    ckpt = newest_checkpoint(run)
    if ckpt is None:
        raise FileNotFoundError(f"{run}: no model_<n>.pt to carry")
    data = torch.load(ckpt, map_location="cpu", weights_only=False)
    torch.save(without_optimizer_moments(data), dest / ckpt.name)
    return dest


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="scripts/gpu_carry_run.py", description=__doc__.split("\n\n")[0]
    )
    ap.add_argument("runs", nargs="+", type=Path, help="run directories under runs/")
    ap.add_argument("--dest", type=Path, default=ROOT / ".carry", help="default: .carry/")
    args = ap.parse_args(argv)
    total = 0
    try:
        for run in args.runs:
            dest = pack(run, args.dest.resolve())
            size = sum(f.stat().st_size for f in dest.rglob("*") if f.is_file())
            total += size
            print(f"{run} -> {dest.relative_to(ROOT)} ({size / 2**20:.1f} MiB)")
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(
        f"carry .carry with the last .whl folder and the reference library: "
        f"{total / 2**20:.1f} MiB of runs"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

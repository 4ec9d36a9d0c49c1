"""A filmstrip of exported policies walking in the deployment loop (C MuJoCo), for the docs.

    MUJOCO_GL=egl python scripts/render_gait.py WALK_EXPORT STAND_EXPORT [--out PNG] [--at S]

WALK_EXPORT / STAND_EXPORT: the ``exported/`` folders ``python play.py <run> --export-only``
writes (or shipped ONNX files). Runs the ``demo`` show up to ``--at`` seconds (walking there),
then renders six frames over one gait cycle, the costume see-through so the legs show.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

sys.path.insert(0, str(Path(__file__).resolve().parent))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from render_robot import render  # noqa: E402

from olaf.paths import REPO_ROOT  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("policies", nargs=2, help="walking and standing exports (folders or files)")
    ap.add_argument("--out", default=str(REPO_ROOT / "docs" / "figures" / "gait_filmstrip.png"))
    ap.add_argument("--at", type=float, default=8.0, help="show time of the first frame (s)")
    ap.add_argument("--title", default="")
    args = ap.parse_args()

    from olaf.runtime.__main__ import _policy_files
    from olaf.runtime.joystick import ShowScript
    from olaf.runtime.loop import Runtime
    from olaf.runtime.policy import Policy

    policies = {}
    for f in _policy_files(args.policies):
        p = Policy.load(f)
        policies[p.kind] = p
    rt = Runtime(policies, source=ShowScript.load("demo"))
    while rt.time < args.at:
        rt.tick()
    period = rt.generators["walk"].period
    frames = []
    for k in range(6):
        while rt.time < args.at + k * period / 6:
            rt.tick()
        img = render(rt.model, rt.data, azimuth=120, elevation=-8, see_through=True)
        frames.append((rt.time, rt.mode, img[40:-20, 120:-120]))
    fig, axes = plt.subplots(1, len(frames), figsize=(2.6 * len(frames), 3.0))
    for ax, (t, mode, img) in zip(axes, frames, strict=True):
        ax.imshow(img)
        ax.set_title(f"t = {t:.2f} s ({mode})", fontsize=9)
        ax.axis("off")
    fig.suptitle(args.title or "one gait cycle of the walking policy (demo show, C MuJoCo)")
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

"""Heel-toe walking (paper "Tracking Performance", second paragraph): a walking policy trained on
the flat-foot reference (``reference.walk.heel_toe=false``) against one trained on the heel-toe
reference, walking forward at a fixed command (default 0.25 m/s, where the heel-toe roll reaches
its full size). Tracking error of each against its own reference, and the sole pitch over the
gait cycle of both policies and both references (the paper judges the flat-foot gait "more
robotic" from video; here the difference is the roll the feet make).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from olaf.eval import metrics, report
from olaf.eval.common import Policy, classify
from olaf.eval.gait import add_walk_arguments, profile, walk_run


def analyse(a: dict, bins: int) -> dict:
    out = {
        "tracking": metrics.tracking_error_stats(a["err"], a["valid"]),
        "falls": int(a["fell"].sum()),
    }
    for foot, side in enumerate(("left", "right")):
        _, p, _ = profile(a, "pitch", foot, bins)
        _, r, _ = profile(a, "ref_pitch", foot, bins)
        out[side] = {
            "pitch_deg": np.degrees(p).tolist(),
            "ref_pitch_deg": np.degrees(r).tolist(),
            "pitch_range_deg": [float(np.degrees(np.nanmin(p))), float(np.degrees(np.nanmax(p)))],
            "ref_pitch_range_deg": [
                float(np.degrees(np.nanmin(r))),
                float(np.degrees(np.nanmax(r))),
            ],
            "pitch_rms_vs_own_reference_deg": float(np.degrees(np.sqrt(np.nanmean((p - r) ** 2)))),
        }
    out.update({k: a["_info"][k] for k in ("wall_s", "steps", "worlds", "command", "period_s")})
    return out


def run(args) -> dict:
    pols = [Policy(p, args.overrides) for p in args.checkpoints]
    flat, heel_toe = classify(pols, lambda p: not p.heel_toe, "trained on the flat-foot reference")
    runs = {
        "flat": walk_run(flat, args, args.seconds, reference_poses=True),
        "heel_toe": walk_run(heel_toe, args, args.seconds, reference_poses=True),
    }
    out: dict[str, Any] = {
        "experiment": "heel-toe",
        "policies": {
            k: {**p.describe(), "heel_toe_reference": p.heel_toe}
            for k, p in (("flat", flat), ("heel_toe", heel_toe))
        },
    }
    for k, a in runs.items():
        out[k] = analyse(a, args.bins)
    # How far each policy's feet are from the heel-toe character's: RMS against that reference.
    ht_ref = np.radians(np.array(out["heel_toe"]["left"]["ref_pitch_deg"]))
    for k in runs:
        p = np.radians(np.array(out[k]["left"]["pitch_deg"]))
        out[k]["left_pitch_rms_vs_heel_toe_reference_deg"] = float(
            np.degrees(np.sqrt(np.nanmean((p - ht_ref) ** 2)))
        )
    print(table(out))
    report.write_json(out, args.json)
    if not args.no_figure:
        print(f"figure: {plot(out, args.bins, args.figure)}")
    return out


def table(out: dict) -> str:
    rows = []
    for k, name in (("flat", "flat-foot reference"), ("heel_toe", "heel-toe reference")):
        r = out[k]
        t, left = r["tracking"], r["left"]
        rows.append(
            [
                f"{name} ({out['policies'][k]['label']})",
                f"{t['mean_deg']:.2f} ± {t['std_deg']:.2f}",
                "{:.1f} .. {:.1f}".format(*tuple(left["pitch_range_deg"])),
                "{:.1f} .. {:.1f}".format(*tuple(left["ref_pitch_range_deg"])),
                left["pitch_rms_vs_own_reference_deg"],
                r["left_pitch_rms_vs_heel_toe_reference_deg"],
                r["falls"],
            ]
        )
    vx = out["heel_toe"]["command"]["vx"]
    return report.format_table(
        [
            "policy",
            "tracking (deg)",
            "left sole pitch (deg)",
            "its reference (deg)",
            "RMS vs own ref (deg)",
            "RMS vs heel-toe ref (deg)",
            "falls",
        ],
        rows,
        title=f"Heel-toe vs flat-foot walking at vx = {vx:.2f} m/s (pitch + = heel up)",
    )


def plot(out: dict, bins: int, path):
    plt = report.pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.6), sharey=True, constrained_layout=True)
    phase = (np.arange(bins) + 0.5) / bins
    for i, side in enumerate(("left", "right")):
        for k, color, name in (("heel_toe", "magenta", "heel-toe"), ("flat", "tab:blue", "flat")):
            r = out[k][side]
            ax[i].plot(phase, r["pitch_deg"], color=color, label=f"{name} policy")
            ax[i].plot(
                phase, r["ref_pitch_deg"], color=color, ls="--", lw=1, label=f"{name} reference"
            )
        ax[i].axhline(0.0, color="k", lw=0.5)
        ax[i].set_title(f"{side} sole", fontsize=9)
        ax[i].set_xlabel("gait phase (left heel strike at 0)")
    ax[0].set_ylabel("sole pitch (deg, + heel up)")
    ax[0].legend(fontsize=8)
    return report.save_figure(fig, path, "heel_toe")


def add_arguments(p) -> None:
    p.add_argument(
        "checkpoints",
        nargs=2,
        metavar="CKPT",
        help="walking policies: flat-foot reference, then heel-toe (the configs decide "
        "when they differ in reference.walk.heel_toe)",
    )
    add_walk_arguments(p, vx=0.25)

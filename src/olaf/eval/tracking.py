"""Tracking performance (paper "Tracking Performance"): each policy for N minutes across the full
range of its control input g_t; mean +- std absolute joint-tracking error over all backbone joints
and time (paper: standing 3.87 +- 2.40 deg, walking 4.02 +- 2.01 deg), falls, the walking torso
velocity against the command, and, in a separate run, survival of paper-style pushes (BDX: 90-150
N and 0-15 N m on the torso for 0.1 s).

g_t: ``random`` (default) redraws every dimension uniformly over its range on the task's own clock
(as in training: 2-6 s standing, 3-8 s walking, 10 % standing still while walking); ``sweep``
moves one dimension at a time nominal -> high -> low -> nominal (play.py's sweep).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from olaf.config import count, finite, non_negative, positive
from olaf.eval import metrics, report
from olaf.eval.common import Policy, Recorder, rollout
from olaf.eval.paper import TRACKING as PAPER
from olaf.managers.command import sweep_command

SPEED_FLOOR_M_S = 0.1  # issue: walking torso velocity within 0.1 m/s of the command on average


def evaluate(policy: Policy, args) -> dict:
    steps = int(round(args.minutes * 60.0 / 0.02))
    env = policy.make_env(
        args.worlds,
        args.device,
        seconds=args.minutes * 60.0,
        randomize=args.randomize,
        neck_T0=args.T0,
        seed=args.seed,
    )
    command = None
    if args.commands == "sweep":
        lo, hi = env.commands.low, env.commands.high
        command = lambda t: sweep_command(lo, hi, t, args.sweep_seconds)  # noqa: E731
    rec = Recorder()

    def record(env, terminated, truncated):
        s = env.state
        extra = {}
        v_path = env.task_kind.path_velocity(env.commands.command)
        if v_path is not None:  # walking: how well the torso follows the commanded path
            extra = {
                "v_xy": s.torso_lin_vel_p[:, :2],
                "g_xy": v_path[:, :2],
                "yaw_rate": s.torso_ang_vel_p[:, 2],
                "g_yaw": v_path[:, 2],
            }
        rec.add(
            g=env.commands.command,
            err=(s.q - env.ref.joint_pos).abs(),
            valid=~(terminated | truncated),
            fell=terminated,
            neck_T=s.temperature[:, env.index.neck].max(dim=1).values,
            **extra,
        )

    g_before = env.commands.command.cpu().numpy().copy()
    done, wall = rollout(env, policy, steps, command, record, name=f"tracking {policy.label}")
    a = rec.arrays()
    valid = a["valid"]
    idx = env.index
    result = {
        "policy": policy.describe(),
        "kind": env.kind,
        "worlds": env.num_envs,
        "minutes_per_world": done * env.dt / 60.0,
        "commands": args.commands,
        "wall_s": wall,
        "tracking": metrics.tracking_error_stats(a["err"], valid),
        "tracking_legs": metrics.tracking_error_stats(a["err"][..., idx.legs.cpu().numpy()], valid),
        "tracking_neck": metrics.tracking_error_stats(a["err"][..., idx.neck.cpu().numpy()], valid),
        "joint_names": list(env.robot.groups["backbone"]),
        "falls": int(a["fell"].sum()),
        # where the falls come from: the command each fallen world was tracking
        "fall_commands": {
            "names": list(env.commands.names),
            "values": metrics.commands_at_falls(a["fell"], a["g"], g_before).round(4).tolist(),
        },
        "neck_T_max_C": float(a["neck_T"].max()),
        "paper_deg": PAPER[env.kind],
    }
    series = {"step_mean_err_deg": np.degrees(a["err"].mean(axis=2))[:, 0]}
    if "v_xy" in a:  # a kind that commands a path velocity (walking)
        window = int(round(env.reference.period / env.dt))
        result["velocity"] = metrics.velocity_tracking(
            a["v_xy"], a["g_xy"], a["yaw_rate"], a["g_yaw"], valid, window
        )
        v, ok = metrics.window_mean(a["v_xy"], valid, window)
        series.update(
            vx=v[:, 0, 0], vx_cmd=metrics.window_mean(a["g_xy"], valid, window)[0][:, 0, 0]
        )
    result["_series"] = series
    result["_abs_err_sample"] = np.degrees(a["err"][valid]).ravel()[:: max(1, valid.size // 20000)]
    if args.push_minutes > 0:
        result["pushes"] = evaluate_pushes(policy, args)
    return result


def evaluate_pushes(policy: Policy, args) -> dict:
    """A separate run with torso pushes every ``push_interval`` seconds (the task's force and
    torque ranges and duration); survived = no fall within ``push_window_s`` after a push."""
    seconds = args.push_minutes * 60.0
    env = policy.make_env(
        args.worlds,
        args.device,
        seconds=seconds,
        randomize=args.randomize,
        pushes=True,
        push_interval_s=tuple(args.push_interval),
        neck_T0=args.T0,
        seed=args.seed + 1,
    )
    push_cfg = env.cfg.events["push_torso"].params
    rec = Recorder()
    prev = torch.zeros(env.num_envs, device=env.device)

    def record(env, terminated, truncated):
        nonlocal prev
        left = env.wrenches.push_time_left
        rec.add(push=metrics.push_starts(left, prev), fell=terminated)
        prev = left.clone()

    done, wall = rollout(
        env, policy, int(round(seconds / env.dt)), None, record, name=f"pushes {policy.label}"
    )
    a = rec.arrays()
    out = metrics.push_survival(a["push"], a["fell"], int(round(args.push_window_s / env.dt)))
    out.update(
        minutes_per_world=done * env.dt / 60.0,
        interval_s=list(args.push_interval),
        force_N=push_cfg.get("force_N", [90.0, 150.0]),
        torque_Nm=push_cfg.get("torque_Nm", [0.0, 15.0]),
        duration_s=push_cfg.get("duration_s", 0.1),
        falls=int(a["fell"].sum()),
        wall_s=wall,
    )
    return out


def run(args) -> dict:
    policies = [Policy(p, args.overrides) for p in args.checkpoints]
    results = [evaluate(p, args) for p in policies]
    out = {"experiment": "tracking", "paper_deg": PAPER, "runs": results}
    print(table(out))
    for line in fall_lines(out):
        print(line)
    public = {
        **out,
        "runs": [{k: v for k, v in r.items() if not k.startswith("_")} for r in results],
    }
    report.write_json(public, args.json)
    if not args.no_figure:
        print(f"figure: {plot(out, args.figure)}")
    return public


def table(out: dict) -> str:
    rows = []
    for r in out["runs"]:
        t, kind = r["tracking"], r["kind"]
        pm, ps = PAPER[kind]
        vel = r.get("velocity", {})
        push = r.get("pushes")
        rows.append(
            [
                r["policy"]["label"],
                kind,
                f"{r['worlds']} x {r['minutes_per_world']:.1f}",
                f"{t['mean_deg']:.2f} ± {t['std_deg']:.2f}",
                f"{pm:.2f} ± {ps:.2f}",
                r["tracking_legs"]["mean_deg"],
                r["tracking_neck"]["mean_deg"],
                r["falls"],
                vel.get("speed_error_mean_m_s", math.nan),
                vel.get("yaw_rate_error_mean_rad_s", math.nan),
                f"{push['survived']}/{push['pushes']}" if push else "-",
                _floors(r),
            ]
        )
    return report.format_table(
        [
            "policy",
            "kind",
            "worlds x min",
            "error (deg)",
            "paper (deg)",
            "legs",
            "neck",
            "falls",
            "speed err (m/s)",
            "yaw-rate err (rad/s)",
            "pushes survived",
            "issue floors",
        ],
        rows,
        title="Tracking: mean ± std |q - q_hat| over backbone joints and time",
    )


def fall_lines(out: dict, most: int = 8) -> list[str]:
    """One line per fall (at most ``most`` per policy): the command it fell under."""
    lines = []
    for r in out["runs"]:
        fc = r["fall_commands"]
        if not fc["values"]:
            continue
        lines.append(f"falls of {r['policy']['label']}, at g = ({', '.join(fc['names'])}):")
        lines += ["  " + ", ".join(f"{x:+.2f}" for x in g) for g in fc["values"][:most]]
        if len(fc["values"]) > most:
            lines.append(f"  ... {len(fc['values']) - most} more in the JSON (fall_commands)")
    return lines


def _floors(r: dict) -> str:
    """The issue's floors: error <= paper, no fall, speed within 0.1 m/s."""
    ok = [r["tracking"]["mean_deg"] <= PAPER[r["kind"]][0], r["falls"] == 0]
    if "velocity" in r:
        ok.append(r["velocity"]["speed_error_mean_m_s"] <= SPEED_FLOOR_M_S)
    return "met" if all(ok) else "NOT met"


def plot(out: dict, path):
    plt = report.pyplot()
    runs = out["runs"]
    fig, axes = plt.subplots(
        len(runs), 3, figsize=(14, 3.2 * len(runs)), squeeze=False, constrained_layout=True
    )
    for ax, r in zip(axes, runs, strict=True):
        t = r["tracking"]
        pm, ps = PAPER[r["kind"]]
        ax[0].hist(r["_abs_err_sample"], bins=60, color="tab:blue", alpha=0.8, density=True)
        ax[0].axvline(t["mean_deg"], color="k", label=f"ours {t['mean_deg']:.2f}°")
        ax[0].axvline(pm, color="magenta", ls="--", label=f"paper {pm}°")
        ax[0].set_xlabel("|q - q_hat| (deg), all joints and steps")
        ax[0].set_title(f"{r['policy']['label']} ({r['kind']})", fontsize=9)
        ax[0].legend(fontsize=8)
        j = np.arange(len(r["joint_names"]))
        ax[1].bar(j, t["per_joint_deg"], yerr=t["per_joint_std_deg"], color="tab:blue", alpha=0.8)
        ax[1].set_xticks(
            j, [n.replace("_", " ") for n in r["joint_names"]], rotation=70, fontsize=7
        )
        ax[1].set_ylabel("mean ± std (deg)")
        s = r["_series"]
        tm = np.arange(len(s["step_mean_err_deg"])) * 0.02
        if "vx" in s:
            tv = (np.arange(len(s["vx"])) + 0.5 * (len(tm) - len(s["vx"]))) * 0.02
            ax[2].plot(tv, s["vx_cmd"], color="k", lw=1, label="vx command")
            ax[2].plot(tv, s["vx"], color="tab:blue", lw=1, label="torso vx (gait-period mean)")
            ax[2].set_ylabel("m/s")
            ax[2].legend(fontsize=8)
            ax[2].set_title("world 0: forward velocity", fontsize=9)
        else:
            ax[2].plot(tm, s["step_mean_err_deg"], color="tab:blue", lw=0.8)
            ax[2].set_ylabel("joint-mean error (deg)")
            ax[2].set_title("world 0: error over time", fontsize=9)
        ax[2].set_xlabel("time (s)")
    return report.save_figure(fig, path, "tracking")


def add_arguments(p) -> None:
    p.add_argument("checkpoints", nargs="+", help="checkpoints (standing and/or walking)")
    p.add_argument("--minutes", type=positive, default=5.0, help="simulated minutes per world")
    p.add_argument("--worlds", type=count, default=4)
    p.add_argument("--commands", choices=("random", "sweep"), default="random")
    p.add_argument("--sweep-seconds", type=positive, default=4.0)
    p.add_argument("--push-minutes", type=non_negative, default=1.0, help="push sub-run (0: none)")
    p.add_argument(
        "--push-interval", type=positive, nargs=2, default=(6.0, 8.0), metavar=("LO", "HI")
    )
    p.add_argument(
        "--push-window-s",
        type=positive,
        default=3.0,
        help="a fall within this long after a push counts against it",
    )
    p.add_argument("--randomize", action="store_true", help="keep the training's randomization")
    p.add_argument("--T0", type=finite, default=45.0, help="neck start temperature (C)")

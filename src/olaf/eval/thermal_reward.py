"""Thermal reward (paper "Thermal Model Evaluation", second half): a standing policy trained
without the thermal reward against one trained with it, on the paper's protocol: look up (neck
pitch command -0.7 rad) and slowly turn the head left and right (neck yaw a sine, default
+-0.6 rad over 20 s). Neck-pitch temperature, mean absolute tracking error and squared neck-pitch
torque over time (paper: without the reward 100 degC within 40 s, where the experiment stopped;
with it a slower rise and tracking relaxed near 80 degC). Then the same motion for an hour with
the thermal policy: mean temperature and tracking error over the final minute (paper: 77.3 degC,
0.14 rad).

The tracking error is reported over all 15 backbone joints (the paper's tracking metric) and over
the 3 neck joints (the paper's 0.14 rad reads like the neck's: see docs/results.md).
"""

from __future__ import annotations

import math

import numpy as np

from olaf.config import count, finite, non_negative, positive
from olaf.eval import report
from olaf.eval.common import Policy, Recorder, classify, command_vector, rollout
from olaf.eval.paper import THERMAL_REWARD as PAPER

STOP_C = 100.0  # the paper stopped the baseline here to protect the actuator


def protocol(env, pitch: float, yaw_amplitude: float, yaw_period_s: float):
    """g(t): look up at ``pitch`` and turn the head left and right, the rest nominal."""

    def g(t: float):
        return command_vector(
            env,
            neck_pitch=pitch,
            neck_yaw=yaw_amplitude * math.sin(2 * math.pi * t / yaw_period_s),
        )

    return g


def run_protocol(policy: Policy, args, seconds: float, stop_at_C: float | None, name: str):
    env = policy.make_env(
        args.worlds, args.device, seconds=seconds, neck_T0=args.T0, seed=args.seed
    )
    pitch_i = env.robot.groups["backbone"].index("neck_pitch")
    neck = env.index.neck
    rec = Recorder()
    hot = {"now": False}

    def record(env, terminated, truncated):
        s = env.state
        err = (s.q - env.ref.joint_pos).abs()
        T = s.temperature[:, pitch_i]
        rec.add(
            T=T,
            tau_sq=s.torque_sq[:, pitch_i],
            err_all=err.mean(1),
            err_neck=err[:, neck].mean(1),
            err_pitch=err[:, pitch_i],
            q_pitch=s.q[:, pitch_i],
            fell=terminated,
        )
        if stop_at_C is not None:
            hot["now"] = bool((T.mean() >= stop_at_C).item())

    g = protocol(env, args.pitch, args.yaw_amplitude, args.yaw_period)
    done, wall = rollout(
        env, policy, int(round(seconds / env.dt)), g, record, stop=lambda: hot["now"], name=name
    )
    a = rec.arrays()
    series = {k: v.mean(axis=1) for k, v in a.items() if k != "fell"}  # mean over worlds
    series["t"] = (np.arange(done) + 1) * env.dt
    return series, {
        "falls": int(a["fell"].sum()),
        "wall_s": wall,
        "steps": done,
        "worlds": env.num_envs,
    }


def first_time(t: np.ndarray, x: np.ndarray, level: float) -> float | None:
    hit = np.flatnonzero(x >= level)
    return float(t[hit[0]]) if len(hit) else None


def summarize(series: dict, info: dict, cool_s: float = 20.0) -> dict:
    t, T = series["t"], series["T"]
    cool = t <= cool_s
    return {
        "seconds": float(t[-1]),
        "T_start_C": float(T[0]),
        "T_end_C": float(T[-1]),
        "T_max_C": float(T.max()),
        "time_to_80C_s": first_time(t, T, 80.0),
        "time_to_100C_s": first_time(t, T, STOP_C),
        "tracking_all_rad_first_20s": float(series["err_all"][cool].mean()),
        "tracking_neck_rad_first_20s": float(series["err_neck"][cool].mean()),
        "tracking_all_rad": float(series["err_all"].mean()),
        "tracking_neck_rad": float(series["err_neck"].mean()),
        "tau_sq_mean": float(series["tau_sq"].mean()),
        **info,
    }


def final_minute(series: dict, info: dict) -> dict:
    t = series["t"]
    last = t > t[-1] - 60.0
    return {
        "minutes": float(t[-1] / 60.0),
        "final_minute_T_C": float(series["T"][last].mean()),
        "final_minute_tracking_all_rad": float(series["err_all"][last].mean()),
        "final_minute_tracking_neck_rad": float(series["err_neck"][last].mean()),
        "final_minute_pitch_error_rad": float(series["err_pitch"][last].mean()),
        "final_minute_tau_sq": float(series["tau_sq"][last].mean()),
        "T_max_C": float(series["T"].max()),
        **info,
    }


def run(args) -> dict:
    """Two policies: the comparison, then the long run of the thermal one; one policy trained
    with the reward: its long run alone (comparing settings or seeds of the thermal policy)."""
    pols = [Policy(p, args.overrides) for p in args.checkpoints]
    for p in pols:
        if p.kind != "stand":
            raise ValueError(f"{p.path} is a {p.kind} policy; this experiment stands and looks up")
    if len(pols) == 2:
        baseline, thermal = classify(
            pols, lambda p: p.reward_weight("neck_temperature") == 0.0, "trained without the reward"
        )
        compared = {"baseline": baseline, "thermal": thermal}
    elif len(pols) == 1:
        (thermal,), compared = pols, {}
        if thermal.reward_weight("neck_temperature") == 0.0:
            raise ValueError(
                f"{thermal.label} was trained without the thermal reward: the long run "
                "alone is for a policy trained with it"
            )
        if args.minutes <= 0:
            raise ValueError("with one checkpoint only the long run is made: --minutes > 0")
    else:
        raise ValueError(
            "thermal-reward takes two checkpoints (without the thermal reward, then with "
            f"it), or one for the long run alone; got {len(pols)}"
        )
    out = {
        "experiment": "thermal-reward",
        "paper": PAPER,
        "protocol": protocol_of(args),
        "policies": {k: described(p) for k, p in (compared or {"thermal": thermal}).items()},
    }
    series = {}
    for key, pol in compared.items():
        stop = STOP_C if key == "baseline" else None
        s, info = run_protocol(pol, args, args.seconds, stop, f"{key} {pol.label}")
        series[key] = s
        out[key] = summarize(s, info)
    if args.minutes > 0:
        s, info = run_protocol(thermal, args, 60.0 * args.minutes, None, "hour")
        series["long"] = s
        out["long"] = final_minute(s, info)
    print(table(out))
    report.write_json(out, args.json)
    if not args.no_figure:
        print(f"figure: {plot(out, series, args.figure)}")
    return out


def protocol_of(args) -> dict:
    return {
        "neck_pitch_rad": args.pitch,
        "yaw_amplitude_rad": args.yaw_amplitude,
        "yaw_period_s": args.yaw_period,
        "T0_C": args.T0,
        "worlds": args.worlds,
    }


def described(policy: Policy) -> dict:
    weight = policy.reward_weight("neck_temperature")
    return {**policy.describe(), "neck_temperature_weight": weight}


def _t(x) -> str:
    return "not reached" if x is None else f"{x:.1f}"


def table(out: dict) -> str:
    if "baseline" not in out:  # one policy: its long run alone
        return long_table(out)
    rows = []
    for key in ("baseline", "thermal"):
        r = out[key]
        rows.append(
            [
                f"{key} ({out['policies'][key]['label']})",
                f"{r['seconds']:.0f}",
                _t(r["time_to_80C_s"]),
                _t(r["time_to_100C_s"]),
                r["T_max_C"],
                r["tracking_all_rad_first_20s"],
                r["tracking_neck_rad_first_20s"],
                r["tracking_neck_rad"],
                r["tau_sq_mean"],
                r["falls"],
            ]
        )
    pitch = out["protocol"]["neck_pitch_rad"]
    text = report.format_table(
        [
            "policy",
            "s",
            "to 80 C (s)",
            "to 100 C (s)",
            "T max (C)",
            "err all, 0-20 s (rad)",
            "err neck, 0-20 s (rad)",
            "err neck (rad)",
            "mean tau^2",
            "falls",
        ],
        rows,
        title=f"Thermal reward: look up (neck pitch {pitch:.2f} rad), turn the head",
    )
    text += "\npaper: without the reward 100 C within 40 s (stopped); with it a slower rise"
    if "long" in out:
        text += "\n\n" + long_table(out)
    return text


def long_table(out: dict) -> str:
    """The long run's final minute beside the paper's hour."""
    r = out["long"]
    return report.format_table(
        [
            "run",
            "minutes",
            "T final min (C)",
            "err all (rad)",
            "err neck (rad)",
            "err pitch (rad)",
            "T max (C)",
            "falls",
            "wall (s)",
        ],
        [
            [
                f"thermal ({out['policies']['thermal']['label']})",
                r["minutes"],
                r["final_minute_T_C"],
                r["final_minute_tracking_all_rad"],
                r["final_minute_tracking_neck_rad"],
                r["final_minute_pitch_error_rad"],
                r["T_max_C"],
                r["falls"],
                r["wall_s"],
            ],
            [
                "paper (hardware, 1 h)",
                60,
                PAPER["hour_final_minute_T_C"],
                PAPER["hour_final_minute_tracking_rad"],
                "",
                "",
                "",
                "",
                "",
            ],
        ],
        title="Long run, final minute",
    )


def plot(out: dict, series: dict, path):
    plt = report.pyplot()
    compared = [k for k in ("baseline", "thermal") if k in series]
    rows = (3 if compared else 0) + (1 if "long" in series else 0)
    fig, ax = plt.subplots(rows, 1, figsize=(9, 2.3 * rows), constrained_layout=True, squeeze=False)
    ax = ax[:, 0] if compared else [None, None, None, ax[0, 0]]
    colors = {"thermal": "magenta", "baseline": "tab:blue"}
    names = {"thermal": "with thermal reward", "baseline": "without"}
    for key in compared:
        s = series[key]
        ax[0].plot(s["t"], s["T"], color=colors[key], label=names[key])
        ax[1].plot(s["t"], s["err_all"], color=colors[key])
        ax[1].plot(s["t"], s["err_neck"], color=colors[key], ls=":", lw=1)
        k = 25  # 0.5 s means: tau^2 ripples at the policy rate
        m = len(s["tau_sq"]) // k * k
        ax[2].plot(s["t"][:m:k], s["tau_sq"][:m].reshape(-1, k).mean(1), color=colors[key])
    if compared:
        ax[0].axhline(80.0, color="k", lw=0.8, ls="--")
        ax[0].axhline(STOP_C, color="r", lw=0.8, ls=":")
        ax[0].set_ylabel("neck pitch T (°C)")
        ax[0].legend(fontsize=8)
        ax[1].set_ylabel("|q - q_hat| (rad)\nall (solid), neck (dotted)")
        ax[2].set_ylabel("neck pitch tau² (N² m²)")
        ax[2].set_xlabel("time (s)")
    if "long" in series:
        s = series["long"]
        tm = s["t"] / 60.0
        ax[3].plot(tm, s["T"], color="magenta", label="T neck pitch (°C)")
        ax[3].axhline(
            PAPER["hour_final_minute_T_C"],
            color="k",
            lw=0.8,
            ls="--",
            label="paper final minute 77.3 °C",
        )
        ax[3].set_ylabel("°C")
        ax[3].set_xlabel("time (min)")
        ax3 = ax[3].twinx()
        ax3.plot(tm, s["err_neck"], color="tab:green", lw=0.7, label="neck error (rad)")
        ax3.set_ylabel("neck err (rad)", color="tab:green")
        # on the twin axes, which are drawn over the first, and between the curves: the
        # temperature levels off high on its axis, the error stays low on its own
        handles = ax[3].get_legend_handles_labels()[0] + ax3.get_legend_handles_labels()[0]
        ax3.legend(handles=handles, fontsize=8, loc="center right")
        ax[3].set_title("Long run with the thermal reward", fontsize=9)
    return report.save_figure(fig, path, "thermal_reward")


def add_arguments(p) -> None:
    p.add_argument(
        "checkpoints",
        nargs="+",
        metavar="CKPT",
        help="standing policies: without the thermal reward, then with it (the "
        "configs decide when they differ in rewards.neck_temperature.weight); or one "
        "policy trained with it, for the long run alone",
    )
    p.add_argument("--seconds", type=positive, default=120.0, help="comparison length")
    p.add_argument(
        "--minutes",
        type=non_negative,
        default=60.0,
        help="long run with the thermal policy (0: skip); 1 h = 180k steps",
    )
    p.add_argument("--worlds", type=count, default=2)
    p.add_argument("--pitch", type=finite, default=-0.7, help="neck pitch command (rad), look up")
    p.add_argument("--yaw-amplitude", type=finite, default=0.6, help="rad")
    p.add_argument("--yaw-period", type=positive, default=20.0, help="s")
    p.add_argument("--T0", type=finite, default=45.0, help="neck start temperature (C)")

"""Foot impact (paper "Foot Impact"): a walking policy trained without the impact-reduction
reward against one trained with it, walking forward at a fixed command. Over a swing phase: sole
vertical velocity and height of the reference and both policies (the paper's figure); per
touchdown: the downward speed just before contact and the impact's velocity change; the footfall
sound level on the velocity model (``metrics.footfall_sound_level_db``, from the touchdown speeds)
and its drop (paper: 13.5 dB lower mean sound level over 5 min, by microphone), beside the
reward's own quantity as a level (``metrics.reward_acceleration_level_db``); tracking error for
both (paper: "largely preserved").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from olaf.eval import metrics, report
from olaf.eval.common import Policy, classify
from olaf.eval.gait import add_walk_arguments, profile, walk_run
from olaf.eval.paper import IMPACT as PAPER

LEFT = 0


def analyse(a: dict, bins: int) -> dict:
    info = a["_info"]
    valid = a["valid"]
    td = metrics.touchdown_speeds(a["foot_vz"], a["foot_dvz_sq"], a["contact"], valid)
    ref_td = metrics.touchdown_speeds(
        a["ref_foot_vz"], np.zeros_like(a["ref_foot_vz"]), a["ref_contact"] > 0.5, valid
    )
    return {
        "tracking": metrics.tracking_error_stats(a["err"], valid),
        "touchdown": td,
        "reference_touchdown_speed_m_s": ref_td["speed_mean_m_s"],
        "sound_level_dB": metrics.footfall_sound_level_db(
            a["foot_vz"], a["contact"], valid, info["dt"]
        ),
        # the reward's own quantity, unsaturated and saturated at its a_max (what the reward
        # sees): a second column, not the sound measure
        "reward_level_dB": metrics.reward_acceleration_level_db(
            a["foot_dvz_sq"], a["contact"], valid, info["dt"], info["substeps"]
        ),
        "reward_level_saturated_dB": metrics.reward_acceleration_level_db(
            a["foot_dvz_sq_clipped"], a["contact"], valid, info["dt"], info["substeps"]
        ),
        "a_max_m_s2": info["a_max"],
        "falls": int(a["fell"].sum()),
        "peak_swing_vz_down_m_s": float(-np.nanmin(profile(a, "foot_vz", LEFT, bins)[1])),
        # the paper's "similarity to the kinematic reference": a smoother landing bought with a
        # lower swing shows here
        "peak_swing_height_m": float(np.nanmax(profile(a, "foot_z", LEFT, bins)[1])),
        "reference_peak_swing_height_m": float(np.nanmax(profile(a, "ref_foot_z", LEFT, bins)[1])),
        **{k: info[k] for k in ("wall_s", "steps", "worlds", "command", "period_s")},
    }


def run(args) -> dict:
    pols = [Policy(p, args.overrides) for p in args.checkpoints]
    baseline, impact = classify(
        pols, lambda p: p.reward_weight("impact_reduction") == 0.0, "trained without the reward"
    )
    runs = {
        "baseline": walk_run(baseline, args, args.seconds),
        "impact": walk_run(impact, args, args.seconds),
    }
    out: dict[str, Any] = {
        "experiment": "impact",
        "paper": PAPER,
        "policies": {
            k: {**p.describe(), "impact_reduction_weight": p.reward_weight("impact_reduction")}
            for k, p in (("baseline", baseline), ("impact", impact))
        },
        "sound_measure": (metrics.footfall_sound_level_db.__doc__ or "").split("\n\n")[0].strip(),
    }
    for k, a in runs.items():
        out[k] = analyse(a, args.bins)
    out["sound_drop_dB"] = out["baseline"]["sound_level_dB"] - out["impact"]["sound_level_dB"]
    out["reward_level_drop_dB"] = (
        out["baseline"]["reward_level_dB"] - out["impact"]["reward_level_dB"]
    )
    print(table(out))
    report.write_json(out, args.json)
    if not args.no_figure:
        print(f"figure: {plot(out, runs, args.bins, args.figure)}")
    return out


def table(out: dict) -> str:
    rows = []
    for k, name in (("baseline", "without impact reward"), ("impact", "with impact reward")):
        r = out[k]
        t, td = r["tracking"], r["touchdown"]
        rows.append(
            [
                f"{name} ({out['policies'][k]['label']})",
                f"{t['mean_deg']:.2f} ± {t['std_deg']:.2f}",
                td["touchdowns"],
                td["speed_mean_m_s"],
                td["speed_p95_m_s"],
                td["impact_dv_mean_m_s"],
                r["sound_level_dB"],
                r["reward_level_dB"],
                r["reward_level_saturated_dB"],
                100 * r["peak_swing_height_m"],
                r["falls"],
            ]
        )
    ref = out["impact"]
    rows.append(
        ["reference", "", "", ref["reference_touchdown_speed_m_s"], "", "", "", "", ""]
        + [100 * ref["reference_peak_swing_height_m"], ""]
    )
    text = report.format_table(
        [
            "policy",
            "tracking (deg)",
            "touchdowns",
            "touchdown speed (m/s)",
            "p95",
            "impact dv (m/s)",
            "footfall sound (dB, velocity model)",
            "reward's quantity (dB re 1 m²/s⁴)",
            f"saturated at {out['impact']['a_max_m_s2']:g} m/s² (dB)",
            "swing apex (cm)",
            "falls",
        ],
        rows,
        title="Foot impact: walking at vx = {:.2f} m/s".format(out["impact"]["command"]["vx"]),
    )
    return text + (
        f"\nfootfall sound drop with the reward (velocity model): {out['sound_drop_dB']:.1f} dB "
        f"(paper, microphone: {PAPER['sound_drop_dB']} dB); the reward's own quantity drops "
        f"{out['reward_level_drop_dB']:.1f} dB"
    )


def plot(out: dict, runs: dict, bins: int, path):
    plt = report.pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True, constrained_layout=True)
    ref = runs["impact"]
    _, ref_c, _ = profile(ref, "ref_contact", LEFT, bins)
    window = metrics.swing_window(ref_c, margin_bins=3)
    period = out["impact"]["period_s"]
    x = (np.arange(len(window)) - 3 + 0.5) / bins * period  # s since reference lift-off
    curves = [
        ("reference", ref, "ref_foot_vz", "ref_foot_z", "tab:green", "-"),
        ("with impact reward", runs["impact"], "foot_vz", "foot_z", "magenta", "-"),
        ("without", runs["baseline"], "foot_vz", "foot_z", "tab:blue", "-"),
    ]
    for name, a, kv, kz, color, ls in curves:
        _, mv, sv = profile(a, kv, LEFT, bins)
        _, mz, sz = profile(a, kz, LEFT, bins)
        ax[0].plot(x, mv[window], color=color, ls=ls, label=name)
        ax[0].fill_between(x, (mv - sv)[window], (mv + sv)[window], color=color, alpha=0.15)
        ax[1].plot(x, 100 * mz[window], color=color, ls=ls)
        ax[1].fill_between(
            x, 100 * (mz - sz)[window], 100 * (mz + sz)[window], color=color, alpha=0.15
        )
    swing_len = (len(window) - 6) / bins * period
    for a_ in ax:
        a_.axvspan(0, swing_len, color="0.9", zorder=0)
    ax[0].set_ylabel("left sole v_z (m/s)")
    ax[0].legend(fontsize=8)
    ax[0].set_title(
        f"Swing phase (shaded: reference swing). Footfall sound drop {out['sound_drop_dB']:.1f} dB "
        f"(paper {PAPER['sound_drop_dB']} dB)",
        fontsize=9,
    )
    ax[1].set_ylabel("left sole height (cm)")
    ax[1].set_xlabel("time since reference lift-off (s)")
    return report.save_figure(fig, path, "impact")


def add_arguments(p) -> None:
    p.add_argument(
        "checkpoints",
        nargs=2,
        metavar="CKPT",
        help="walking policies: without the impact-reduction reward, then with it (the "
        "configs decide when they differ in rewards.impact_reduction.weight)",
    )
    add_walk_arguments(p, vx=0.2)

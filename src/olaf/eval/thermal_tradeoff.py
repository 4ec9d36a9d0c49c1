"""Thermal trade-off: where the thermal CBF reward, as PPO's discount weighs it, should put the
neck-pitch temperature of a standing policy holding the thermal experiment's look-up pose. No
policy is run; this is a model of the trade, to set beside what trained policies do
(``thermal-reward``) and to choose a training change before paying for it.

The model, per second of a sustained pose (reward weights from the task, Table I's plant):

- The policy holds the head eps rad below the reference's pitch (``--pitch``, default -0.7) and
  pays the neck joint-position term w_q eps^2 (w_q = 40). The neck pitch needs the head's
  gravity torque at that pitch, tau(eps), from the MuJoCo model's statics.
- While the barrier is violated its penalty is w_T (beta tau^2 - alpha (T - T_amb)
  - gamma_T (T_max - T)), with T clipped to the observation clip: torque costs w_T beta per
  N^2 m^2 at once, and again later through the temperature it raises (time constant 1/alpha).
- PPO discounts by gamma per policy step, a rate kappa = -ln(gamma) / dt. A sustained change of
  tau^2 from a steady state between T_max and the upper clip changes the discounted penalty at
  the charge c(kappa) = w_T beta (1 + (gamma_T - alpha) / (alpha + kappa)) per N^2 m^2 and
  sustained second (``torque_charge``): w_T beta when only the present counts (kappa -> inf),
  w_T beta gamma_T / alpha when the steady state does (kappa = 0).
- The policy takes the eps that minimises w_q eps^2 + c tau(eps)^2; its level is the plant's
  steady state T_amb + beta tau^2 / alpha. Two edges: under T_max nothing is charged, so a level
  the charge would put below T_max sits at T_max; above the upper clip the temperature term is
  constant, so there only w_T beta charges torque, and the level is the myopic one.

Only the neck makes the trade here. A policy that also leans its torso gets the same torque for
less tracking penalty, so for a given charge it runs cooler than this model says; the myopic
level is the hottest a policy that optimises its reward should settle at.
"""

from __future__ import annotations

import argparse
import inspect
import math
from dataclasses import asdict

import mujoco
import numpy as np

from olaf.config import finite
from olaf.eval import paper, report
from olaf.eval.thermal_fit import ThermalParams
from olaf.robot import load_robot
from olaf.tasks import load_task
from olaf.terms.rewards import temperature_barrier

DEFAULT_DISCOUNTS = (0.98, 0.99, 0.995, 0.998, 0.999, 1.0)


def discount_rate(gamma: float, dt: float) -> float:
    """kappa (1/s) with gamma^(t/dt) = exp(-kappa t); 0 for gamma = 1 (the steady state)."""
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"a discount must lie in (0, 1], got {gamma}")
    return -math.log(gamma) / dt


def torque_charge(weight: float, plant: ThermalParams, gamma_T: float, kappa: float) -> float:
    """Discounted thermal-CBF cost of a sustained unit of tau^2, per sustained second.

    The immediate term w beta, plus the temperature term w (gamma_T - alpha) dT, where dT follows
    beta/alpha (1 - exp(-alpha t)); discounted at rate kappa and divided by 1/kappa (a sustained
    second's weight). kappa = inf is the myopic charge.
    """
    if math.isinf(kappa):
        return weight * plant.beta
    return weight * plant.beta * (1.0 + (gamma_T - plant.alpha) / (plant.alpha + kappa))


def holding_torque(robot, offsets: np.ndarray, pitch: float, key: str = "look_up") -> np.ndarray:
    """|Neck-pitch gravity torque| (N m) with the head held ``offsets`` rad below ``pitch``.

    Statics of the MuJoCo model (qfrc_bias at zero velocity) in the ``key`` keyframe's stance.
    Positive offsets lower the head from looking up, towards where it needs less torque.
    """
    m = robot.model
    d = mujoco.MjData(m)
    qa = robot.qpos_ids(["neck_pitch"])[0]
    dof = robot.dof_ids(["neck_pitch"])[0]
    out = np.empty(len(offsets))
    for i, eps in enumerate(offsets):
        mujoco.mj_resetDataKeyframe(m, d, m.key(key).id)
        d.qpos[qa] = pitch + eps
        mujoco.mj_forward(m, d)
        out[i] = abs(d.qfrc_bias[dof])
    return out


def best_trade(offsets, tau, tracking_weight: float, charge: float) -> int:
    """Index of the offset that minimises w_q eps^2 + c tau(eps)^2."""
    return int(np.argmin(tracking_weight * offsets**2 + charge * tau**2))


def predicted_level(model: dict, kappa: float) -> dict:
    """The model's level at discount rate ``kappa`` (see the module's docstring)."""
    plant, off, tau = model["thermal"], model["offsets"], model["tau"]
    T_max, clip_hi = model["T_max"], model["clip"][1]

    def at(charge):
        i = best_trade(off, tau, model["tracking_weight"], charge)
        return i, float(plant.steady_state(tau[i] ** 2))

    c_band = torque_charge(model["weight"], plant, model["gamma_T"], kappa)
    c = c_band
    i, T = at(c)
    regime = "in the band"
    if T > clip_hi:
        # Above the clip the temperature term is flat: only the immediate charge is left.
        c = torque_charge(model["weight"], plant, model["gamma_T"], math.inf)
        i, T = at(c)
        regime = "above the clip"
    elif T < T_max:
        # Nothing is charged below T_max: the policy tracks more until the level reaches it.
        hot = plant.steady_state(tau**2) >= T_max
        i = int(np.flatnonzero(hot)[-1]) if hot.any() else len(off) - 1
        T = T_max
        regime = "at T_max"
    return {
        "charge_band": c_band,
        "charge": c,
        "offset_rad": float(off[i]),
        "tau_sq": float(tau[i] ** 2),
        "level_C": T,
        "regime": regime,
    }


def build_model(cfg, robot, pitch: float, max_offset: float = 0.7, step: float = 1e-3) -> dict:
    """What the trade needs from a task config and the robot."""
    rewards = cfg.rewards
    term = rewards["neck_temperature"]
    # The term's own defaults where the task does not set them.
    params = {
        k: v.default
        for k, v in inspect.signature(temperature_barrier).parameters.items()
        if v.default is not inspect.Parameter.empty
    } | dict(term.params)
    neck = robot.actuator_params("neck")
    i = robot.groups["neck"].index("neck_pitch")
    offsets = np.arange(0.0, max_offset + 0.5 * step, step)
    return {
        "weight": float(term.weight),
        "T_max": float(cfg.thermal.T_max if params["t_max"] is None else params["t_max"]),
        "gamma_T": float(params["gamma"]),
        "tracking_weight": float(rewards["neck_joint_position"].weight),
        "clip": tuple(float(c) for c in cfg.thermal.clip),
        "thermal": ThermalParams(
            *(float(neck[f"thermal_{k}"][i]) for k in ("alpha", "beta", "T_ambient"))
        ),
        "dt": float(robot.model.opt.timestep * cfg.sim.decimation),
        "pitch": pitch,
        "offsets": offsets,
        "tau": holding_torque(robot, offsets, pitch),
    }


def tradeoff(model: dict, discounts) -> list[dict]:
    rows = []
    for g in discounts:
        kappa = discount_rate(g, model["dt"])
        rows.append(
            {
                "discount": g,
                "horizon_s": math.inf if kappa == 0 else 1 / kappa,
                **predicted_level(model, kappa),
            }
        )
    rows.append({"discount": None, "horizon_s": 0.0, **predicted_level(model, math.inf)})
    return rows


def discount_list(text: str) -> list[float]:
    """``--discounts 0.99,0.995``: each in (0, 1]."""
    try:
        out = [float(g) for g in text.split(",") if g.strip()]
        for g in out:
            discount_rate(g, 1.0)
    except ValueError as e:
        raise argparse.ArgumentTypeError(
            f"{text!r}: comma-separated discounts in (0, 1] ({e})"
        ) from None
    return out


def add_arguments(p) -> None:
    p.add_argument("--task", default="olaf_stand", help="task whose rewards weigh the trade")
    p.add_argument("--pitch", type=finite, default=-0.7, help="neck pitch command (rad)")
    p.add_argument(
        "--discounts",
        type=discount_list,
        default=list(DEFAULT_DISCOUNTS),
        help="PPO discounts to tabulate, comma-separated (1.0: the steady state)",
    )


def table(result: dict) -> str:
    m = result["model"]
    rows = [
        [
            "myopic" if r["discount"] is None else f"{r['discount']:g}",
            r["horizon_s"],
            r["charge_band"],
            r["offset_rad"],
            r["tau_sq"],
            r["level_C"],
            r["regime"],
        ]
        for r in result["rows"]
    ]
    head = [
        "discount",
        "1/kappa (s)",
        "charge per tau^2 in the band",
        "head offset (rad)",
        "tau^2",
        "level (C)",
        "where",
    ]
    title = (
        f"thermal trade-off, {result['task']}: w_T {m['weight']:g}, w_q {m['tracking_weight']:g},"
        f" T_max {m['T_max']:g} C, clip {m['clip'][0]:g}-{m['clip'][1]:g} C, look-up "
        f"{m['pitch']:g} rad holds {m['tau_at_pitch']:.2f} N m "
        f"(steady {result['level_no_reward_C']:.1f} C)"
    )
    return report.format_table(head, rows, title)


def plot(result: dict, path):
    plt = report.pyplot()
    m = result["model"]
    rows = [r for r in result["rows"] if r["discount"] is not None]
    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    h = [min(r["horizon_s"], 1e3) for r in rows]
    ax.plot(h, [r["level_C"] for r in rows], "o-", color="tab:red", label="model's level")
    myopic = result["rows"][-1]["level_C"]
    ax.axhline(myopic, color="tab:red", ls=":", label=f"myopic ({myopic:.1f} C)")
    ax.axhline(m["T_max"], color="k", ls="--", lw=1, label=f"T_max {m['T_max']:g} C")
    ax.axhspan(m["clip"][1], max(myopic, m["clip"][1]) + 3, color="0.9", label="above the clip")
    hour = paper.THERMAL_REWARD["hour_final_minute_T_C"]
    ax.axhline(hour, color="tab:green", lw=1, label=f"paper, 1 h: {hour:g} C")
    for r, x in zip(rows, h, strict=True):
        label = "steady" if r["discount"] == 1.0 else f"{r['discount']:g}"
        ax.annotate(label, (x, r["level_C"]), textcoords="offset points", xytext=(4, 6))
    ax.set_xscale("log")
    ax.set_xlabel(
        "discount horizon 1/kappa (s); the plant's time constant is "
        f"{1 / m['thermal']['alpha']:.0f} s"
    )
    ax.set_ylabel("neck-pitch level (C)")
    ax.set_title("Where the discounted thermal reward puts the level (neck-only trade)")
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return report.save_figure(fig, path, "thermal_tradeoff")


def run(args) -> dict:
    """``python -m olaf.eval thermal-tradeoff [--task T] [--discounts ...] [key=value ...]``."""
    cfg = load_task(args.task, args.overrides)
    if "neck_temperature" not in cfg.rewards or "neck_joint_position" not in cfg.rewards:
        raise ValueError(f"task {args.task!r} lacks neck_temperature or neck_joint_position")
    model = build_model(cfg, load_robot(), args.pitch)
    every = slice(None, None, 10)  # the torque curve at 0.01 rad in the JSON
    result = {
        "experiment": "thermal-tradeoff",
        "task": cfg.name,
        "overrides": list(args.overrides),
        "model": {
            **{k: v for k, v in model.items() if k not in ("offsets", "tau", "thermal")},
            "thermal": asdict(model["thermal"]),
            "tau_at_pitch": float(model["tau"][0]),
            "torque_curve": {"offset_rad": model["offsets"][every], "tau": model["tau"][every]},
        },
        "level_no_reward_C": float(model["thermal"].steady_state(model["tau"][0] ** 2)),
        "rows": tradeoff(model, args.discounts),
    }
    print(table(result))
    report.write_json(result, args.json)
    if not args.no_figure:
        result["figure"] = str(plot(result, args.figure))
        print(f"figure: {result['figure']}")
    return result

"""The ``thermal-fit`` experiment: the thermal model's fit (``olaf.eval.thermal_fit``) on a log or
on the demo, validated, tabled and plotted.

``demo`` makes the paper's experiment in simulation: 30 minutes of neck-pitch torque from scripted
head motions (inverse dynamics of the MuJoCo model), a neck actuator whose thermal plant is richer
than the model (winding and housing nodes, copper resistance rising with temperature, torque
ripple, sensor noise, 1 degC quantisation as the actuator reports), fit on the first 20 minutes,
validate on the unseen last 10 starting at the measured temperature.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from olaf.config import count, positive
from olaf.eval import report, thermal_fit
from olaf.eval.paper import THERMAL_FIT as PAPER
from olaf.eval.thermal_fit import ThermalParams, euler_simulate, fit, validate
from olaf.eval.thermal_log import DT, ThermalLog, read_log, to_segments, write_log
from olaf.eval.thermal_plant import demo_logs
from olaf.robot import load_robot

# ``python -m olaf.eval thermal-fit --help``: the model and its fits, then the demo
MODEL = thermal_fit.__doc__.split("\n\nThe log and its segments")[0]
HELP = MODEL + "\n\n" + __doc__.split("\n\n", 1)[1]


def run(args) -> dict:
    """``python -m olaf.eval thermal-fit [log.csv] [--validate val.csv] [--demo]``."""
    result: dict = {"experiment": "thermal-fit", "dt_s": DT, "paper": PAPER}
    truth = None
    if args.demo:
        logs = demo_logs(
            seed=args.seed, fit_minutes=args.fit_minutes, validation_minutes=args.validation_minutes
        )
        out_dir = Path(args.log_dir)
        fit_csv = write_log(out_dir / "thermal_fit_demo_fit.csv", logs["fit"])
        val_csv = write_log(out_dir / "thermal_fit_demo_validation.csv", logs["validation"])
        fit_log, val_log = logs["fit"], logs["validation"]
        truth = logs["truth_winding_C"][logs["n_fit"] :]
        result["demo"] = {
            "seed": args.seed,
            "plant": logs["plant"],
            "fit_csv": str(fit_csv),
            "validation_csv": str(val_csv),
            "torque_source": "MuJoCo inverse dynamics of scripted head motions (neck pitch)",
        }
        if args.repeats > 1:
            result["demo"]["repeats"] = demo_repeats(args)
    else:
        if not args.log:
            raise ValueError("thermal-fit: give a log CSV or --demo")
        fit_log = read_log(args.log)
        val_log = read_log(args.validate) if args.validate else None
        result["log"] = str(args.log)
        result["validation_log"] = str(args.validate) if args.validate else None

    methods = ["output", "equation"] if args.method == "both" else [args.method]
    result["fits"] = {}
    for m in methods:
        params, info = fit(fit_log, m)
        entry = {**asdict(params), "fit_rmse_C": info["rmse_C"], "fit_minutes": _minutes(fit_log)}
        if val_log is not None:
            v = validate(params, val_log)
            entry.update({k: v[k] for k in ("mae_C", "rmse_C", "max_abs_C")})
            entry["validation_minutes"] = _minutes(val_log)
            if truth is not None:
                entry["mae_vs_true_winding_C"] = float(np.mean(np.abs(v["predicted"] - truth)))
        result["fits"][m] = entry
    if val_log is not None:
        table1 = ThermalParams(PAPER["alpha"], PAPER["beta"], PAPER["T_ambient"])
        v = validate(table1, val_log)
        result["table_I_on_this_validation"] = {k: v[k] for k in ("mae_C", "rmse_C")}

    print(table(result))
    if "repeats" in result.get("demo", {}):
        r = result["demo"]["repeats"]
        mae = np.array(r["mae_C"])
        print(
            f"output-error fit over {len(mae)} demo seeds: validation MAE {mae.mean():.2f} ± "
            f"{mae.std():.2f} C (min {mae.min():.2f}, max {mae.max():.2f})"
        )
    report.write_json(result, args.json)
    if not args.no_figure:
        fig_path = plot(result, fit_log, val_log, truth, methods[0], args.figure)
        result["figure"] = str(fig_path)
        print(f"figure: {fig_path}")
    return result


def demo_repeats(args) -> dict:
    """The demo with other head-motion and noise seeds: how much the MAE depends on the log."""
    robot = load_robot()
    out: dict[str, list] = {"seeds": [], "mae_C": [], "alpha": [], "beta": [], "T_ambient": []}
    for seed in range(args.seed, args.seed + args.repeats):
        logs = demo_logs(seed, args.fit_minutes, args.validation_minutes, robot=robot)
        params, _ = fit(logs["fit"], "output")
        out["seeds"].append(seed)
        out["mae_C"].append(validate(params, logs["validation"])["mae_C"])
        for k in ("alpha", "beta", "T_ambient"):
            out[k].append(getattr(params, k))
    return out


def _minutes(log: ThermalLog) -> float:
    return float((log.time_s[-1] - log.time_s[0] + DT) / 60.0)


def table(result: dict) -> str:
    rows = [
        [
            "paper (Table I, hardware)",
            PAPER["alpha"],
            PAPER["beta"],
            PAPER["T_ambient"],
            "",
            PAPER["validation_mae_C"],
        ]
    ]
    for m, e in result["fits"].items():
        rows.append(
            [
                f"fit: {m} error",
                e["alpha"],
                e["beta"],
                e["T_ambient"],
                e["fit_rmse_C"],
                e.get("mae_C", ""),
            ]
        )
    if "table_I_on_this_validation" in result:
        rows.append(
            [
                "Table I params on this log",
                PAPER["alpha"],
                PAPER["beta"],
                PAPER["T_ambient"],
                "",
                result["table_I_on_this_validation"]["mae_C"],
            ]
        )
    return report.format_table(
        [
            "model",
            "alpha (1/s)",
            "beta (C/s/Nm^2)",
            "T_ambient (C)",
            "fit RMSE (C)",
            "validation MAE (C)",
        ],
        rows,
        title="Thermal model fit (explicit Euler, 50 Hz)",
    )


def plot(result, fit_log, val_log, truth, method, path):
    plt = report.pyplot()
    params = ThermalParams(*(result["fits"][method][k] for k in ("alpha", "beta", "T_ambient")))
    rows = 3 if val_log is not None else 2
    fig, ax = plt.subplots(rows, 1, figsize=(9, 2.6 * rows), constrained_layout=True)
    if val_log is not None:
        v = validate(params, val_log)
        tm = (v["time_s"] - v["time_s"][0]) / 60.0
        ax[0].plot(
            tm,
            v["measured"],
            color="tab:green",
            lw=0.8,
            drawstyle="steps-post",
            label="measured (whole degrees)",
        )
        if truth is not None:
            ax[0].plot(tm, truth, color="0.3", lw=0.6, label="true winding (plant)")
        ax[0].plot(tm, v["predicted"], color="magenta", lw=1.3, label="predicted")
        ax[0].set_title(
            f"Validation on an unseen {_minutes(val_log):.0f} min log: MAE {v['mae_C']:.2f} °C "
            f"(paper: {PAPER['validation_mae_C']} °C)"
        )
        ax[0].set_ylabel("T (°C)")
        ax[0].legend(loc="upper right", fontsize=8)
    f_ax = ax[-2]
    segs = to_segments(fit_log)
    for i, s in enumerate(segs):
        pred = euler_simulate(params, s.torque**2, s.temperature[0])
        tm = (s.time_s - fit_log.time_s[0]) / 60.0
        f_ax.plot(
            tm, s.temperature, color="tab:green", lw=1.0, label="measured" if i == 0 else None
        )
        f_ax.plot(tm, pred, color="magenta", lw=1.0, label="fitted model" if i == 0 else None)
    f_ax.set_title(
        f"Fit ({method} error) on {_minutes(fit_log):.0f} min: alpha {params.alpha:.4f}, "
        f"beta {params.beta:.3f}, T_amb {params.T_ambient:.2f}"
    )
    f_ax.set_ylabel("T (°C)")
    f_ax.legend(loc="upper right", fontsize=8)
    both_t = np.concatenate([fit_log.time_s] + ([val_log.time_s] if val_log is not None else []))
    both_tau = np.concatenate([fit_log.torque] + ([val_log.torque] if val_log is not None else []))
    k = max(1, int(round(1.0 / DT)))  # 1 s means: the raw 50 Hz trace is a solid band
    m = len(both_tau) // k * k
    ax[-1].plot(
        (both_t[:m:k] - both_t[0]) / 60.0,
        (both_tau[:m] ** 2).reshape(-1, k).mean(1),
        color="tab:blue",
        lw=0.8,
    )
    if val_log is not None:
        ax[-1].axvline((val_log.time_s[0] - both_t[0]) / 60.0, color="k", ls="--", lw=0.8)
    ax[-1].set_ylabel("tau² (N² m², 1 s mean)")
    ax[-1].set_xlabel("time (min)")
    ax[-1].set_title("Neck-pitch squared torque (fit | validation)")
    return report.save_figure(fig, path, "thermal_fit")


def add_arguments(p) -> None:
    p.add_argument("log", nargs="?", help="CSV log with time_s, torque_Nm, temperature_C")
    p.add_argument("--validate", help="CSV log to validate on (simulated from its first reading)")
    p.add_argument(
        "--demo",
        action="store_true",
        help="generate 20 + 10 min from a simulated neck actuator (richer plant)",
    )
    p.add_argument(
        "--method",
        choices=("output", "equation", "both"),
        default="both",
        help="least-squares error to minimise (default: both, output first)",
    )
    p.add_argument("--fit-minutes", type=positive, default=20.0)
    p.add_argument("--validation-minutes", type=positive, default=10.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--repeats",
        type=count,
        default=1,
        help="--demo: also fit this many seeds (from --seed) and report the spread",
    )
    p.add_argument("--log-dir", default="runs/eval", help="where --demo writes its CSV logs")

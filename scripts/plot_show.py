"""Figures of docs/runtime.md: show-function maps and their fit errors, the jaw feedforward, and
a scripted show run through the runtime.

    python scripts/plot_show.py [--out docs/figures] [--show demo]

Writes runtime_show_maps.png, runtime_jaw_feedforward.png and runtime_show_timeline.png. The
show runs on the PD-on-reference stand-in with the harness (no trained policy needed), so the
timeline shows the runtime's machinery, not a learned policy's tracking.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from olaf.robot import load_robot  # noqa: E402
from olaf.runtime.jaw_bench import jaw_study  # noqa: E402
from olaf.runtime.linkages import ARM_LINKAGE, EYE_PITCH_LINKAGE, EYELID_LINKAGE  # noqa: E402
from olaf.runtime.mechanisms import upper_jaw_angle  # noqa: E402
from olaf.runtime.show_maps import (  # noqa: E402
    fit_report,
    fit_show_maps,
    grid_samples,
    region_from_robot,
)

DEG = 180.0 / np.pi


def plot_maps(robot, out: Path) -> None:
    region = region_from_robot(robot)
    maps = fit_show_maps(region)
    fig, ax = plt.subplots(2, 2, figsize=(11, 8.5))
    names = ("left_shoulder_swing", "left_shoulder_pitch")
    n = 81
    f = grid_samples(region, names, n)
    _, a2 = ARM_LINKAGE.actuator(f[:, 0], f[:, 1])
    _, p_fit = ARM_LINKAGE.functional(f[:, 0], maps.arm_a2(f))
    S, P = (f[:, 0] * DEG).reshape(n, n), (f[:, 1] * DEG).reshape(n, n)
    c = ax[0, 0].contourf(S, P, (a2 * DEG).reshape(n, n), 20, cmap="viridis")
    fig.colorbar(c, ax=ax[0, 0], label="actuator 2 (deg)")
    ax[0, 0].set(
        xlabel="arm swing (deg)", ylabel="arm pitch (deg)", title="Arm 5-bar: actuator 2 (exact)"
    )
    err = ((p_fit - f[:, 1]) * DEG).reshape(n, n)
    lim = np.abs(err).max()
    c = ax[0, 1].contourf(S, P, err, 21, cmap="RdBu_r", vmin=-lim, vmax=lim)
    fig.colorbar(c, ax=ax[0, 1], label="pitch error (deg)")
    rep = fit_report(maps)["arm_2"]
    ax[0, 1].set(
        xlabel="arm swing (deg)",
        ylabel="arm pitch (deg)",
        title=f"Cubic map: pitch error, max {rep.functional_max * DEG:.2f}, "
        f"rms {rep.functional_rms * DEG:.2f} deg",
    )
    a = ax[1, 0]
    twin = a.twinx()
    for name, link, m, color in (
        ("eye pitch", EYE_PITCH_LINKAGE, maps.eye_pitch, "C0"),
        ("eyelid", EYELID_LINKAGE, maps.eyelid, "C1"),
    ):
        key = "eye_pitch" if name == "eye pitch" else "eyelid"
        phi = np.linspace(*region[key], 301)
        th = link.actuator(phi)
        a.plot(phi * DEG, th * DEG, color=color, label=f"{name}: loop closure")
        a.plot(phi * DEG, m(phi[:, None]) * DEG, "--", color=color, label=f"{name}: first order")
        twin.plot(phi * DEG, (link.functional(m(phi[:, None])) - phi) * DEG, ":", color=color)
    a.set(xlabel="functional angle (deg)", ylabel="actuator angle (deg)", title="Eye 4-bars")
    twin.set_ylabel("functional error of the fit (deg, dotted)")
    a.legend(fontsize=8, loc="upper left")
    q = np.linspace(0.0, 0.6, 121)
    ax[1, 1].plot(q * DEG, upper_jaw_angle(q) * DEG, color="C3")
    ax[1, 1].set(
        xlabel="lower jaw opening (deg, actuator)",
        ylabel="upper jaw lift (deg)",
        title="Jaw: upper jaw through its 4-bar",
    )
    for x in ax.flat:
        x.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "runtime_show_maps.png", dpi=120)
    plt.close(fig)


def plot_jaw(robot, out: Path) -> dict:
    j = jaw_study(robot)
    ff, costume = j["feedforward"], j["costume"]
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.2))
    q = np.linspace(0.0, 0.6, 200)
    ax[0].plot(j["q"] * DEG, j["tau"], "o", label="measured holding torque (bench)")
    ax[0].plot(
        q * DEG,
        ff.torque(q),
        label=f"fit c0 + c1 q + c_cos cos q (rms {1e3 * j['fit_rms']:.0f} mN m)",
    )
    ax[0].plot(q * DEG, -costume.torque(q), ":", color="gray", label="-costume torque (model)")
    ax[0].set(xlabel="jaw (deg)", ylabel="torque (N m)", title="Jaw feedforward")
    ax[0].legend(fontsize=8)
    t = j["t"]
    ax[1].plot(t, j["target"] * DEG, color="k", lw=2, label="target (spoken line)")
    ax[1].plot(t, j["q_pd"] * DEG, label=f"PD: rms error {j['rms_pd'] * DEG:.2f} deg")
    ax[1].plot(t, j["q_ff"] * DEG, label=f"PD + feedforward: {j['rms_ff'] * DEG:.2f} deg")
    ax[1].set(xlabel="time (s)", ylabel="jaw (deg)", title="Jaw tracking against the costume")
    ax[1].legend(fontsize=8)
    for x in ax:
        x.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "runtime_jaw_feedforward.png", dpi=120)
    plt.close(fig)
    return j


def plot_show(robot, out: Path, show: str) -> dict:
    from olaf.runtime.joystick import ShowScript
    from olaf.runtime.loop import Runtime, RuntimeOptions

    rt = Runtime(source=ShowScript.load(show), robot=robot, options=RuntimeOptions(harness=True))
    s = rt.run()
    A = rt.log.arrays()
    t, walking = A["time"], A["mode"] == "walk"
    fig = plt.figure(figsize=(13, 9))
    gs = fig.add_gridspec(3, 3)
    axes = [fig.add_subplot(gs[i, :2]) for i in range(3)]
    xy = fig.add_subplot(gs[:, 2])

    def shade(a):
        edges = np.flatnonzero(np.diff(np.r_[0, walking.astype(int), 0]))
        for k0, k1 in zip(edges[::2], edges[1::2], strict=True):
            a.axvspan(t[k0], t[k1 - 1], color="C2", alpha=0.08)
        for e in s.events:
            if e.type in ("audio", "policy_switch"):
                a.axvline(e.time, color="C3" if e.type == "audio" else "C2", lw=0.8, ls="--")

    g = A["command"]
    a = axes[0]
    a.plot(t, np.where(walking, g[:, 3], np.nan), label="vx (m/s)")
    a.plot(t, np.where(walking, g[:, 5], np.nan), label="yaw rate (rad/s)")
    a.plot(
        t,
        np.where(~walking, g[:, 6] - rt.plan.posture[3], np.nan) * 10,
        label="torso height - neutral (x10, m)",
    )
    a.plot(t, np.where(~walking, g[:, 4], np.nan), label="torso pitch (rad)")
    a.set(
        ylabel="g_t",
        title=f"Show '{show}': control input (green: walking; dashed: switches, audio)",
    )
    a.legend(fontsize=8, ncol=4, loc="upper right")
    a = axes[1]
    for k, name in ((0, "neck pitch"), (1, "neck yaw"), (2, "neck roll")):
        a.plot(t, g[:, k], label=name)
    a.set(ylabel="rad", title="Gaze (neck targets in g_t): idles, clips and the joystick")
    a.legend(fontsize=8, ncol=3, loc="upper right")
    a = axes[2]
    for k, name in (
        (4, "jaw"),
        (9, "eyelid"),
        (3, "right shoulder pitch"),
        (1, "left shoulder pitch"),
        (6, "eye yaw"),
    ):
        a.plot(t, A["show_q"][:, k], label=name)
    a.set(xlabel="time (s)", ylabel="rad", title="Show functions (measured, functional)")
    a.legend(fontsize=8, ncol=5, loc="upper right")
    for a in axes:
        shade(a)
        a.grid(alpha=0.3)
    xy.plot(A["torso_pos"][:, 0], A["torso_pos"][:, 1], label="torso")
    xy.plot(A["path_frame"][:, 0], A["path_frame"][:, 1], "--", label="path frame")
    xy.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title="Walk (stand-in on the harness)")
    xy.legend(fontsize=8)
    xy.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "runtime_show_timeline.png", dpi=120)
    plt.close(fig)
    return {"summary": s, "plan": rt.plan}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/figures")
    ap.add_argument("--show", default="demo")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    robot = load_robot()
    plot_maps(robot, out)
    j = plot_jaw(robot, out)
    print(f"jaw tracking rms {j['rms_pd'] * DEG:.2f} -> {j['rms_ff'] * DEG:.2f} deg")
    r = plot_show(robot, out, args.show)
    s = r["summary"]
    print(
        f"show {args.show}: {s.sim_seconds:.1f} s in {s.wall_seconds:.1f} s (real-time factor "
        f"{s.real_time_factor:.2f}), switches {s.switches}, fell {s.fell}"
    )


if __name__ == "__main__":
    main()

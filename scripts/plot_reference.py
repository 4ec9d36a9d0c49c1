"""Figures of the animation references for docs/reference.md.

    python scripts/plot_reference.py     # writes docs/figures/reference_*.png, prints numbers

Walk cycles are solved here at 144 phases per cycle with the project's generator parameters
(robots/olaf/reference.yaml), exactly as the cached library solves its 50; the summary numbers
come from the cached library (built if missing).
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from olaf.paths import REPO_ROOT  # noqa: E402
from olaf.reference import load_library, load_reference_params, summary  # noqa: E402
from olaf.reference.gait import LEFT, RIGHT  # noqa: E402
from olaf.reference.params import replace  # noqa: E402
from olaf.reference.walk_solve import solve_walk_command, support_margins  # noqa: E402
from olaf.robot import load_robot  # noqa: E402

FIG = REPO_ROOT / "docs" / "figures"
N = 144
SIDES = (("left", LEFT, "tab:blue"), ("right", RIGHT, "tab:red"))


def foot_kinematics(robot, qpos):
    """Lowest-point height (n, 2) and pitch (n, 2; + = toe down) of both feet by FK."""
    m, d = robot.model, mujoco.MjData(robot.model)
    ids = [robot.foot_geom_ids(s) for s in ("left", "right")]
    r = m.geom_size[ids[0][0], 0]
    h, pitch = np.zeros((len(qpos), 2)), np.zeros((len(qpos), 2))
    for i, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        for s, sid in enumerate(robot.foot_site_ids):
            R = d.site_xmat[sid].reshape(3, 3)
            pitch[i, s] = np.arctan2(-R[2, 0], R[2, 2])
            h[i, s] = d.geom_xpos[ids[s], 2].min() - r
    return h, pitch


def shade_contact(ax, phase, contact, color):
    c = contact.astype(bool)
    edges = np.flatnonzero(np.diff(np.r_[0, c, 0]))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(phase[a], phase[min(b, len(phase) - 1)], color=color, alpha=0.08, lw=0)


def plot_heel_toe(robot, params, cycles):
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    cmd, res = cycles["forward"]
    phase = np.arange(N) / N
    h, pitch = foot_kinematics(robot, res["qpos"])
    contact = res["fields"]["contact"]
    for name, s, col in SIDES:
        shade_contact(axes[0], phase, contact[:, s], col)
        axes[0].plot(phase, 100 * h[:, s], color=col, label=f"{name} foot")
        axes[1].plot(phase, np.degrees(pitch[:, s]), color=col, label=f"{name} foot")
    axes[0].axhline(3, color="k", ls=":", lw=0.8)
    axes[0].text(0.01, 3.3, "3 cm clearance", fontsize=8)
    axes[0].set_ylabel("lowest point height (cm)")
    axes[1].set_ylabel("foot pitch (deg)\n+ heel up, - toe up")
    axes[1].set_xlabel("gait phase $\\phi$ (left heel strike at 0, right at 0.5; shaded: stance)")
    axes[1].axhline(0, color="k", lw=0.5)
    axes[0].legend(loc="upper center", ncol=2, fontsize=8)
    axes[0].set_title(f"Heel-toe walk cycle, command (vx, vy, yaw rate) = {cmd}")
    fig.tight_layout()
    fig.savefig(FIG / "reference_heel_toe.png", dpi=110)
    plt.close(fig)


def plot_joints(robot, cycles):
    cmd, res = cycles["forward"]
    phase = np.arange(N) / N
    q = res["fields"]["leg_pos"]
    names = [n.replace("left_", "") for n in robot.groups["left_leg"]]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, (side, s, _) in zip(axes, SIDES, strict=True):
        for j, n in enumerate(names):
            ax.plot(phase, np.degrees(q[:, 6 * s + j]), label=n)
        shade_contact(ax, phase, res["fields"]["contact"][:, s], "k")
        ax.set_title(
            f"{side} leg" + (" (knee bends forward)" if s == LEFT else " (knee bends backward)")
        )
        ax.set_xlabel("gait phase $\\phi$ (shaded: stance)")
    axes[0].set_ylabel("joint angle (deg)")
    axes[1].legend(fontsize=8, loc="upper right")
    fig.suptitle(
        f"Leg joint angles over one cycle, command {cmd}: "
        "identical legs, the right one turned 180 deg"
    )
    fig.tight_layout()
    fig.savefig(FIG / "reference_joints.png", dpi=110)
    plt.close(fig)


def plot_footprints(robot, params, cycles):
    fig, axes = plt.subplots(2, 2, figsize=(12, 8.5))
    for ax, key in zip(axes.ravel(), ("forward", "turn", "lateral", "backward"), strict=True):
        cmd, res = cycles[key]
        cyc = res["cycle"]
        t = np.linspace(0, 3 * cyc.T, 3 * N, endpoint=False)
        for _, s, col in SIDES:
            # every stance that overlaps the three cycles: the flat footprint and its spheres,
            # numbered by step (step k lands at k Ts; the right foot's first is the one it
            # already stands on at phi = 0)
            for j in range(-1, 3):
                start = s * cyc.Ts + j * cyc.T
                if start + cyc.T_stance < 0 or start > t[-1]:
                    continue
                fp, yaw = cyc.footprint(np.array([s]), np.array([j]))
                R = np.array([[np.cos(yaw[0]), -np.sin(yaw[0])], [np.sin(yaw[0]), np.cos(yaw[0])]])
                sp = fp[0, :2] + cyc.foot.spheres[:, :2] @ R.T
                hull = sp[[0, 1, 3, 2, 0]]
                ax.fill(hull[:, 0], hull[:, 1], color=col, alpha=0.25)
                for c in sp:
                    ax.add_patch(plt.Circle(c, cyc.foot.radius, color=col, fill=False, lw=0.5))
                step = 2 * j + s + 1
                ax.text(*fp[0, :2], str(step), ha="center", va="center", fontsize=8, color=col)
            pos = cyc.foot_state(s, t)["pos"]
            ax.plot(pos[:, 0], pos[:, 1], color=col, lw=0.4, alpha=0.5)
        com = cyc.com_world(t)
        zmp = cyc.zmp_reference(t)
        path, _ = cyc.path_pose(t)
        ax.plot(path[:, 0], path[:, 1], "k--", lw=0.8, label="path frame")
        ax.plot(com[:, 0], com[:, 1], color="tab:green", lw=1.2, label="CoM")
        ax.plot(zmp[:, 0], zmp[:, 1], color="tab:orange", lw=0.8, label="ZMP reference")
        ax.set_aspect("equal")
        ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(4))
        ax.set_title(f"{key}: (vx, vy, yaw rate) = {cmd}", fontsize=10)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    fig.suptitle(
        "Footprints of three cycles from above, numbered by step (left blue, right red; circles:"
        " contact spheres)"
    )
    fig.tight_layout()
    fig.savefig(FIG / "reference_footprints.png", dpi=110)
    plt.close(fig)


def plot_ablation(robot, cycles):
    fig, axes = plt.subplots(2, 2, figsize=(11, 5.5), sharex=True, sharey="row")
    phase = np.arange(N) / N
    for col, key in enumerate(("forward", "flat")):
        cmd, res = cycles[key]
        h, pitch = foot_kinematics(robot, res["qpos"])
        for name, s, c in SIDES:
            shade_contact(axes[0, col], phase, res["fields"]["contact"][:, s], c)
            axes[0, col].plot(phase, 100 * h[:, s], color=c, label=f"{name}")
            axes[1, col].plot(phase, np.degrees(pitch[:, s]), color=c)
        axes[0, col].set_title("heel-toe (walk.heel_toe: true)" if key == "forward" else
                               "flat foot ablation (walk.heel_toe: false)")  # fmt: skip
        axes[1, col].set_xlabel("gait phase $\\phi$")
    axes[0, 0].set_ylabel("lowest point height (cm)")
    axes[1, 0].set_ylabel("foot pitch (deg, + heel up)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(
        f"The paper's ablation: the same command {cycles['flat'][0]} with and without heel-toe"
    )
    fig.tight_layout()
    fig.savefig(FIG / "reference_ablation.png", dpi=110)
    plt.close(fig)


def plot_zmp(robot, cycles):
    cmd, res = cycles["forward"]
    cyc, t = res["cycle"], res["t"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    margin = support_margins(cyc, t, res["zmp"])
    path, yaw = cyc.path_pose(t)

    def lateral(p):
        return -np.sin(yaw) * (p[:, 0] - path[:, 0]) + np.cos(yaw) * (p[:, 1] - path[:, 1])

    phase = np.arange(N) / N
    axes[0].plot(
        phase, 100 * lateral(cyc.zmp_reference(t)), color="tab:orange", label="ZMP reference"
    )
    axes[0].plot(
        phase, 100 * lateral(res["zmp"]), color="k", lw=0.8, label="multibody ZMP (mj_inverse)"
    )
    axes[0].plot(phase, 100 * lateral(cyc.com_world(t)), color="tab:green", label="CoM")
    w = cyc.width / 2
    for s, c in ((1, "tab:blue"), (-1, "tab:red")):
        axes[0].axhspan(100 * (s * w - 0.025), 100 * (s * w + 0.025), color=c, alpha=0.1)
    axes[0].set_ylabel("lateral position in the path frame (cm)")
    axes[0].set_xlabel("gait phase $\\phi$ (bands: the feet's width)")
    axes[0].legend(fontsize=8)
    axes[1].plot(phase, 1000 * margin, color="k")
    axes[1].axhline(0, color="r", lw=0.8)
    axes[1].set_ylabel("ZMP margin to the support polygon (mm)")
    axes[1].set_xlabel("gait phase $\\phi$")
    fig.suptitle(f"Balance of the walk {cmd}: the multibody ZMP stays inside the support polygon")
    fig.tight_layout()
    fig.savefig(FIG / "reference_zmp.png", dpi=110)
    plt.close(fig)


def main():
    FIG.mkdir(parents=True, exist_ok=True)
    robot = load_robot()
    params = load_reference_params()
    flat = replace(params, walk={"heel_toe": False})
    todo = {
        "forward": (params, (0.4, 0.0, 0.0)),
        "turn": (params, (0.2, 0.0, 0.8)),
        "lateral": (params, (0.0, 0.15, 0.0)),
        "backward": (params, (-0.2, 0.0, 0.0)),
        "flat": (flat, (0.4, 0.0, 0.0)),
    }
    cycles = {k: (c, solve_walk_command(robot, p, c, n_phase=N)) for k, (p, c) in todo.items()}
    plot_heel_toe(robot, params, cycles)
    plot_joints(robot, cycles)
    plot_footprints(robot, params, cycles)
    plot_ablation(robot, cycles)
    plot_zmp(robot, cycles)
    for k, (c, r) in cycles.items():
        print(k, c, json.dumps({s: round(v, 5) for s, v in r["stats"].items()}))
    lib = load_library(robot, params)
    print(json.dumps(summary(lib), indent=1))
    print("figures in", Path(FIG).relative_to(REPO_ROOT))


if __name__ == "__main__":
    main()

"""Offline: one walk command's heel-toe cycle (gait.WalkCycle), sampled at n_phase phases and
solved by whole-body IK on the model; velocities come from the IK Jacobian, so they are the
exact time derivatives of the solved poses. The CoM plan is corrected for the multibody ZMP
(the dynamics filter), and the cycle's diagnostics (IK errors, ZMP margins, clearance, slip,
joint limits) are measured."""

from __future__ import annotations

import numpy as np

from olaf.reference import lipm, metrics
from olaf.reference.gait import LEFT, RIGHT, WalkCycle, foot_geometry
from olaf.reference.ik import WholeBodyIK
from olaf.reference.library import GeneratorError
from olaf.reference.np_frames import (
    canonical,
    mat_to_quat,
    quat_mul,
    rot_matrix,
    to_path_frame,
    vec_to_path,
    yaw_quat,
)
from olaf.reference.params import ReferenceParams
from olaf.reference.support import contact_points, support_margin


def _ik_cycle(cycle: WalkCycle, t, ik: WholeBodyIK, ikp, command, seeds=None):
    """Whole-body IK and velocities at the sample times t (world frame)."""
    tg = cycle.targets(t)
    n, m = len(t), ik.m
    qpos, qvel = np.empty((n, m.nq)), np.zeros((n, m.nv))
    errs = np.empty((n, 3))
    q = None
    for i in range(n):
        seed = q if seeds is None else seeds[i]
        res = ik.solve(
            mat_to_quat(tg["torso_rot"][i]),
            tg["foot_pos"][i],
            tg["foot_rot"][i],
            tg["com"][i],
            seed=seed,
        )
        if res.pos_err > ikp.pos_tol or res.rot_err > ikp.rot_tol:
            raise GeneratorError(
                f"walk command {tuple(map(float, command))} phase {i / n:.3f}: foot IK error "
                f"{res.pos_err * 1e3:.2f} mm / {np.degrees(res.rot_err):.2f} deg (out of reach?); "
                "shrink the walk.vx/vy/yaw_rate grid or the stride (walk.period)"
            )
        q = res.qpos
        qpos[i], errs[i] = q, (res.pos_err, res.rot_err, res.com_err)
        v, qd = ik.velocity(
            q, tg["foot_vel"][i], tg["foot_ang_vel"][i], tg["com_vel"][i], tg["torso_ang_vel"][i]
        )
        qvel[i, 0:3], qvel[i, 3:6] = v, rot_matrix(q[3:7]).T @ tg["torso_ang_vel"][i]
        qvel[i, ik.leg_dof] = qd
    return tg, qpos, qvel, errs


def walk_qacc(cycle: WalkCycle, t: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """Accelerations of a sampled cycle by periodic central differences. The torso's world
    linear velocity is periodic only in the turning path frame, so it is differenced there."""
    dt = t[1] - t[0]
    acc = (np.roll(qvel, -1, 0) - np.roll(qvel, 1, 0)) / (2 * dt)
    _, yaw = cycle.path_pose(t)
    v = (qvel[:, 0] + 1j * qvel[:, 1]) * np.exp(-1j * yaw)
    dv = (np.roll(v, -1) - np.roll(v, 1)) / (2 * dt)
    a = (dv + 1j * cycle.wz * v) * np.exp(1j * yaw)
    acc[:, 0], acc[:, 1] = a.real, a.imag
    return acc


def zmp_offset(robot, cycle: WalkCycle, t, qpos, qvel):
    """Multibody ZMP of the solved samples (world) and its offset from the cart-table ZMP of
    the planned CoM, in the path frame (complex)."""
    zmp = metrics.multibody_zmp(robot, qpos, qvel, walk_qacc(cycle, t, qvel))
    off = zmp - cycle.zmp_world(t)
    _, yaw = cycle.path_pose(t)
    return zmp, (off[:, 0] + 1j * off[:, 1]) * np.exp(-1j * yaw)


def solve_walk_command(
    robot,
    params: ReferenceParams,
    command,
    n_phase: int | None = None,
    ik: WholeBodyIK | None = None,
    with_stats: bool = True,
) -> dict:
    """One walk cycle on the model: path-frame fields (n_phase, dim), full world qpos/qvel
    (n_phase, nq/nv) and diagnostics. Raises GeneratorError if the IK misses its tolerance.

    The CoM is planned by the periodic LIPM, solved by IK, and then re-planned
    `walk.dynamics_passes` times for the ZMP offset the full multibody dynamics add (swing legs,
    waddling torso), measured with mj_inverse: the final motion's multibody ZMP follows the
    reference, not just the pendulum's."""
    wp, ikp = params.walk, params.ik
    n = n_phase or wp.n_phase
    cycle = WalkCycle(wp, foot_geometry(robot), command)
    t = np.arange(n) * cycle.T / n
    ik = ik or WholeBodyIK(robot, ikp)
    seeds = None
    for k in range(wp.dynamics_passes + 1):
        tg, qpos, qvel, errs = _ik_cycle(cycle, t, ik, ikp, command, seeds)
        zmp, offset = zmp_offset(robot, cycle, t, qpos, qvel)
        if k < wp.dynamics_passes:
            cycle.correct_zmp(offset)
            seeds = qpos
    pos, yaw = cycle.path_pose(t)
    out = {
        "torso_pos": to_path_frame(pos, yaw, qpos[:, 0:3]),
        "torso_quat": canonical(quat_mul(yaw_quat(-yaw), qpos[:, 3:7])),
        "torso_lin_vel": vec_to_path(yaw, qvel[:, 0:3]),
        "torso_ang_vel": vec_to_path(yaw, tg["torso_ang_vel"]),
        "leg_pos": qpos[:, ik.leg_qpos],
        "leg_vel": qvel[:, ik.leg_dof],
        "contact": tg["contact"].astype(float),
        "foot_pos": to_path_frame(pos, yaw, tg["foot_pos"]).reshape(n, 6),
        "com": to_path_frame(pos, yaw, tg["com"]),  # the planned whole-body CoM
    }
    result = {"fields": out, "qpos": qpos, "qvel": qvel, "t": t, "cycle": cycle, "zmp": zmp}
    result["zmp_offset"] = offset
    if with_stats:
        result["stats"] = walk_stats(
            robot, qpos, qvel, tg["contact"], errs, cycle, ik, t, zmp, offset
        )
    return result


def zmp_margin_dense(cycle: WalkCycle, offset: np.ndarray, n: int = 200) -> np.ndarray:
    """Margins over n times of the cart-table ZMP plus the (interpolated) multibody offset."""
    tt = np.arange(n) * cycle.T / n
    off = lipm.FourierSeries(offset, cycle.T)(tt)
    _, yaw = cycle.path_pose(tt)
    off_w = off * np.exp(1j * yaw)
    zmp = cycle.zmp_world(tt) + np.stack([off_w.real, off_w.imag], -1)
    return support_margins(cycle, tt, zmp)


def support_margins(cycle: WalkCycle, t: np.ndarray, zmp: np.ndarray) -> np.ndarray:
    spheres = np.concatenate([cycle.sphere_centres(s, t) for s in (LEFT, RIGHT)], 1)
    r = cycle.foot.radius
    return np.array([support_margin(zmp[i], contact_points(spheres[i], r)) for i in range(len(t))])


def walk_stats(robot, qpos, qvel, contact, errs, cycle, ik, t, zmp, offset) -> dict:
    heights = metrics.foot_heights(robot, qpos)
    agree = metrics.contact_agreement(heights, contact)
    q = qpos[:, ik.leg_qpos]
    return {
        "ik_pos_err": float(errs[:, 0].max()),
        "ik_rot_err": float(errs[:, 1].max()),
        "com_err": float(errs[:, 2].max()),
        "zmp_margin": float(support_margins(cycle, t, zmp).min()),
        "zmp_margin_dense": float(zmp_margin_dense(cycle, offset).min()),
        "zmp_tracking": float(np.abs(zmp - cycle.zmp_reference(t)).max()),
        "foot_distance": float(metrics.foot_distance(robot, qpos).min()),
        "swing_clearance": metrics.swing_clearance(heights, contact),
        "stance_slip": metrics.stance_slip(robot, qpos, contact, periodic=False),
        "stance_max_height": agree["stance_max_height"],
        "joint_limit_margin": float(np.minimum(q - ik.lo, ik.hi - q).min()),
        "max_joint_vel": float(np.abs(qvel[:, ik.leg_dof]).max()),
    }

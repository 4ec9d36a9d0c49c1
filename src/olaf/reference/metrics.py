"""Checks of a reference motion on the MuJoCo model (forward kinematics of solved poses): foot
distance, clearance, sliding, contact agreement and the multibody ZMP. Used by the generator's
statistics, the tests and the docs' plots."""

from __future__ import annotations

import copy

import mujoco
import numpy as np


def _data(robot):
    return mujoco.MjData(robot.model)


def foot_spheres(robot, qpos: np.ndarray) -> np.ndarray:
    """World centres (n, 2, k, 3) of both feet's contact spheres for full qpos rows (n, nq)."""
    m, d = robot.model, _data(robot)
    ids = np.stack([robot.foot_geom_ids("left"), robot.foot_geom_ids("right")])
    out = np.empty((qpos.shape[0], 2, ids.shape[1], 3))
    for i, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        out[i] = d.geom_xpos[ids]
    return out


def sphere_radius(robot) -> float:
    return float(robot.model.geom_size[robot.foot_geom_ids("left")[0], 0])


def foot_heights(robot, qpos: np.ndarray) -> np.ndarray:
    """Height (n, 2) of each foot's lowest point above the ground."""
    return foot_spheres(robot, qpos)[..., 2].min(-1) - sphere_radius(robot)


def foot_distance(robot, qpos: np.ndarray) -> np.ndarray:
    """Smallest signed distance (n,) between any left and any right foot collision geom
    (mj_geomDistance, so it is what the simulator's foot-foot contact would see)."""
    m, d = robot.model, _data(robot)
    left, right = robot.foot_geom_ids("left"), robot.foot_geom_ids("right")
    out = np.empty(qpos.shape[0])
    for i, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        out[i] = min(
            mujoco.mj_geomDistance(m, d, int(a), int(b), 1.0, None) for a in left for b in right
        )
    return out


def swing_clearance(heights: np.ndarray, contact: np.ndarray) -> float:
    """Smallest, over the swings of both feet, of the highest lift of the foot's lowest point."""
    best = []
    for s in range(2):
        swing = ~contact[:, s].astype(bool)
        if swing.any():
            best.append(heights[swing, s].max())
    return float(min(best)) if best else 0.0


def stance_slip(
    robot, qpos: np.ndarray, contact: np.ndarray, periodic: bool = True, tol: float = 1e-4
) -> float:
    """Largest displacement (m) between consecutive samples of a foot's material point that
    touches the ground in both (a sphere's bottom point at the first), while the foot is in
    stance. Rolling without slip moves it by only about r dtheta^2 / 2; sliding by the slide.
    (World-frame poses: pass periodic=False unless the last sample wraps onto the first.)"""
    m, d = robot.model, _data(robot)
    r = sphere_radius(robot)
    bodies = robot.foot_body_ids
    ids = [robot.foot_geom_ids("left"), robot.foot_geom_ids("right")]
    n = qpos.shape[0]
    poses = []
    for q in qpos:
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        poses.append(
            [
                (d.xpos[b].copy(), d.xmat[b].reshape(3, 3).copy(), d.geom_xpos[g].copy())
                for b, g in zip(bodies, ids, strict=True)
            ]
        )
    worst = 0.0
    for i in range(n if periodic else n - 1):
        j = (i + 1) % n
        for s in range(2):
            if not (contact[i, s] and contact[j, s]):
                continue
            (pi, Ri, gi), (pj, Rj, gj) = poses[i][s], poses[j][s]
            both = (gi[:, 2] - r < tol) & (gj[:, 2] - r < tol)
            for c in gi[both]:
                bottom = c - np.array([0.0, 0.0, r])
                local = Ri.T @ (bottom - pi)
                worst = max(worst, float(np.linalg.norm(pj + Rj @ local - bottom)))
    return worst


def contact_agreement(heights: np.ndarray, contact: np.ndarray, touch_tol: float = 1e-3) -> dict:
    """How well the flags agree with the geometry: stance feet touch, swing feet are off the
    ground except right at lift-off and touchdown (which the swing starts and ends at rest)."""
    c = contact.astype(bool)
    return {
        "stance_max_height": float(heights[c].max()) if c.any() else 0.0,
        "swing_min_height": float(heights[~c].min()) if (~c).any() else np.inf,
    }


def multibody_zmp(robot, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> np.ndarray:
    """ZMP (n, 2) of the full multibody motion: the ground point about which the external wrench
    needed to produce it (mj_inverse, no contacts) has no horizontal moment."""
    m = copy.deepcopy(robot.model)
    m.opt.disableflags |= (
        mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    )  # the wrench must come from outside
    d = mujoco.MjData(m)
    out = np.empty((qpos.shape[0], 2))
    for i in range(qpos.shape[0]):
        d.qpos[:], d.qvel[:], d.qacc[:] = qpos[i], qvel[i], qacc[i]
        mujoco.mj_inverse(m, d)
        f = d.qfrc_inverse[0:3]
        R = d.xmat[robot.body_id("torso")].reshape(3, 3)
        tau = R @ d.qfrc_inverse[3:6]  # free joint rotational dofs: body frame, about the origin
        o = qpos[i, 0:3]
        out[i, 0] = o[0] - (tau[1] + o[2] * f[0]) / f[2]
        out[i, 1] = o[1] + (tau[0] - o[2] * f[1]) / f[2]
    return out

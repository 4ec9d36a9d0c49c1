"""Offline: the standing poses, feet fixed at the stance positions, the torso at the commanded
orientation and height, the CoM over the feet, solved by whole-body IK with their
diagnostics (IK errors, CoM support margin, joint-limit margin)."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np

from olaf.reference.gait import foot_geometry, rot_x, rot_y, rot_z
from olaf.reference.ik import WholeBodyIK
from olaf.reference.library import STAND_FIELDS, GeneratorError
from olaf.reference.np_frames import canonical, mat_to_quat
from olaf.reference.params import ReferenceParams
from olaf.reference.support import contact_points, support_margin


def stand_targets(robot, params: ReferenceParams):
    """Foot site poses of the standing stance in the path frame: flat, facing forward, at
    +-stance_width/2 beside the origin (the midpoint between the feet)."""
    geom = foot_geometry(robot)
    w = params.walk.stance_width if params.walk.stance_width is not None else geom.stance_width
    foot_pos = np.array([[0.0, 0.5 * w, 0.0], [0.0, -0.5 * w, 0.0]])
    return foot_pos, np.stack([np.eye(3), np.eye(3)]), geom


def solve_stand_slice(
    robot, params: ReferenceParams, i_roll: int, ik: WholeBodyIK | None = None
) -> dict:
    """Standing poses for one roll value over the pitch x yaw x height grid (warm-started in
    grid order, so the result does not depend on how the work is split)."""
    sp, ikp = params.stand, params.ik
    ik = ik or WholeBodyIK(robot, ikp)
    foot_pos, foot_rot, geom = stand_targets(robot, params)
    roll = sp.roll[i_roll]
    shape = (len(sp.pitch), len(sp.yaw), len(sp.height))
    fields = {k: np.zeros(shape + (d,)) for k, d in STAND_FIELDS.items()}
    errs, margins, limits = np.zeros(shape + (2,)), np.zeros(shape), np.zeros(shape)
    com_xy = np.zeros(3)
    m = robot.model
    d = mujoco.MjData(m)
    for a, b in itertools.product(range(shape[0]), range(shape[1])):
        q = None  # each height sweep starts from `stand`; heights warm-start each other
        for c in range(shape[2]):
            R = rot_z(np.array(sp.yaw[b])) @ rot_y(np.array(sp.pitch[a])) @ rot_x(np.array(roll))
            res = ik.solve(mat_to_quat(R), foot_pos, foot_rot, com_xy, seed=q, torso_z=sp.height[c])
            if res.pos_err > ikp.pos_tol or res.rot_err > ikp.rot_tol:
                raise GeneratorError(
                    f"stand pose roll {roll} pitch {sp.pitch[a]} yaw {sp.yaw[b]} "
                    f"height {sp.height[c]}: "
                    f"foot IK error {res.pos_err * 1e3:.2f} mm / {np.degrees(res.rot_err):.2f} deg "
                    "(out of reach?); shrink the stand grid"
                )
            q = res.qpos
            idx = (a, b, c)
            fields["torso_pos"][idx] = q[0:3]
            fields["torso_quat"][idx] = canonical(q[3:7])
            fields["leg_pos"][idx] = q[ik.leg_qpos]
            fields["contact"][idx] = 1.0
            fields["foot_pos"][idx] = foot_pos.ravel()
            errs[idx] = res.pos_err, res.rot_err
            d.qpos[:] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            spheres = np.concatenate(
                [d.geom_xpos[robot.foot_geom_ids(s)] for s in ("left", "right")]
            )
            fields["com"][idx] = d.subtree_com[ik.torso]
            margins[idx] = support_margin(
                d.subtree_com[ik.torso][:2], contact_points(spheres, geom.radius)
            )
            limits[idx] = np.minimum(q[ik.leg_qpos] - ik.lo, ik.hi - q[ik.leg_qpos]).min()
    return {
        "fields": fields,
        "ik_pos_err": errs[..., 0],
        "ik_rot_err": errs[..., 1],
        "com_margin": margins,
        "joint_limit_margin": limits,
    }

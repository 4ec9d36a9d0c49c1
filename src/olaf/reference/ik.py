"""Whole-body inverse kinematics of the asymmetric legs on the MuJoCo model (offline, CPU).

Unknowns: the torso position (all three coordinates, or x and y when its height is given) and the
12 leg joints. Targets: the pose (position + orientation) of both foot sites and the whole-body
centre of mass (what the LIPM plans), with the torso orientation given. That is a square system,
solved by damped least squares (Newton steps with mj_jacSite / mj_jacSubtreeCom), clamping the
joints to their limits. The legs are identical, not mirrored (the right one is the left turned
180 deg about z, so its knee bends backward): the `stand` keyframe seeds each leg on its own
branch, and warm starts keep it there.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from olaf.reference.params import IKParams


@dataclass
class IKResult:
    qpos: np.ndarray
    pos_err: float  # m, worst foot position error
    rot_err: float  # rad, worst foot orientation error
    com_err: float  # m
    iters: int


def _rot_err(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """World-frame rotation vector taking R to R_target."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, (R_target @ R.T).ravel())
    v = np.empty(3)
    mujoco.mju_quat2Vel(v, q, 1.0)
    return v


class WholeBodyIK:
    def __init__(self, robot, params: IKParams | None = None):
        self.robot = robot
        self.m = robot.model
        self.d = mujoco.MjData(self.m)
        self.p = params or IKParams()
        self.sites = robot.foot_site_ids
        self.torso = robot.body_id("torso")
        self.leg_qpos = robot.qpos_ids("legs")
        self.leg_dof = robot.dof_ids("legs")
        rng = robot.joint_range("legs")
        self.lo, self.hi = rng[:, 0], rng[:, 1]
        self.stand = robot.keyframe_qpos("stand")
        nv = self.m.nv
        self._jp = np.zeros((3, nv))
        self._jr = np.zeros((3, nv))
        self._jc = np.zeros((3, nv))

    def _forward(self, qpos):
        self.d.qpos[:] = qpos
        mujoco.mj_kinematics(self.m, self.d)
        mujoco.mj_comPos(self.m, self.d)

    def com(self) -> np.ndarray:
        return self.d.subtree_com[self.torso].copy()

    def _jacobian(self, free_axes, com_axes):
        """Rows: left foot (pos, rot), right foot (pos, rot), CoM[com_axes]; columns: torso
        translation[free_axes] then the 12 leg dofs. Also the columns of the torso rotation."""
        cols = np.concatenate([np.asarray(free_axes, dtype=int), self.leg_dof])
        rows, rows_rot = [], []
        for sid in self.sites:
            mujoco.mj_jacSite(self.m, self.d, self._jp, self._jr, sid)
            rows += [self._jp[:, cols].copy(), self._jr[:, cols].copy()]
            rows_rot += [self._jp[:, 3:6].copy(), self._jr[:, 3:6].copy()]
        mujoco.mj_jacSubtreeCom(self.m, self.d, self._jc, self.torso)
        rows.append(self._jc[com_axes][:, cols])
        rows_rot.append(self._jc[com_axes][:, 3:6])
        return np.vstack(rows), np.vstack(rows_rot)

    def _error(self, foot_pos, foot_rot, com, com_axes):
        e = []
        for k, sid in enumerate(self.sites):
            e.append(foot_pos[k] - self.d.site_xpos[sid])
            e.append(_rot_err(foot_rot[k], self.d.site_xmat[sid].reshape(3, 3)))
        e.append((com - self.com())[com_axes])
        return np.concatenate(e)

    def solve(
        self,
        torso_quat: np.ndarray,
        foot_pos: np.ndarray,
        foot_rot: np.ndarray,
        com: np.ndarray,
        seed: np.ndarray | None = None,
        torso_z: float | None = None,
    ) -> IKResult:
        """Joint configuration (full qpos) whose feet are at foot_pos/foot_rot (2, 3)/(2, 3, 3) and
        whose CoM is at com (3,) (only its x, y when torso_z is given), torso orientation fixed."""
        free_axes = [0, 1, 2] if torso_z is None else [0, 1]
        com_axes = [0, 1, 2] if torso_z is None else [0, 1]
        q = (self.stand if seed is None else seed).copy()
        q[3:7] = torso_quat
        if torso_z is not None:
            q[2] = torso_z
        nf = len(free_axes)
        it = 0
        while it < self.p.max_iters:
            it += 1
            self._forward(q)
            e = self._error(foot_pos, foot_rot, com, com_axes)
            if np.abs(e).max() < self.p.tol:
                break
            A, _ = self._jacobian(free_axes, com_axes)
            lam = self.p.damping
            dx = np.linalg.solve(A.T @ A + lam**2 * np.eye(A.shape[1]), A.T @ e)
            q[free_axes] += dx[:nf]
            q[self.leg_qpos] = np.clip(q[self.leg_qpos] + dx[nf:], self.lo, self.hi)
        self._forward(q)
        e = self._error(foot_pos, foot_rot, com, com_axes)
        ep = max(np.linalg.norm(e[0:3]), np.linalg.norm(e[6:9]))
        er = max(np.linalg.norm(e[3:6]), np.linalg.norm(e[9:12]))
        return IKResult(q.copy(), float(ep), float(er), float(np.linalg.norm(e[12:])), it)

    def velocity(
        self,
        qpos: np.ndarray,
        foot_vel: np.ndarray,
        foot_ang_vel: np.ndarray,
        com_vel: np.ndarray,
        torso_ang_vel: np.ndarray,
        torso_z_fixed: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Torso linear velocity (3,) and leg joint velocities (12,) that move the feet and CoM
        with the given world velocities while the torso turns at torso_ang_vel (world): the
        derivative of the IK constraints, so velocities are consistent with the positions."""
        free_axes = [0, 1] if torso_z_fixed else [0, 1, 2]
        com_axes = free_axes
        self._forward(qpos)
        A, B = self._jacobian(free_axes, com_axes)
        R = self.d.xmat[self.torso].reshape(3, 3)
        w_local = R.T @ torso_ang_vel  # the free joint's angular velocity is in the body frame
        b = np.concatenate(
            [foot_vel[0], foot_ang_vel[0], foot_vel[1], foot_ang_vel[1], com_vel[com_axes]]
        )
        x = np.linalg.solve(A, b - B @ w_local)
        v = np.zeros(3)
        v[free_axes] = x[: len(free_axes)]
        return v, x[len(free_axes) :]

"""Numpy frame helpers of the offline solve: quaternions (w, x, y, z), rotation matrices and
world -> path-frame conversion of sampled motions (the online, batched torch versions are in
``path_frame`` and ``olaf.rotations``)."""

from __future__ import annotations

import mujoco
import numpy as np


def mat_to_quat(R: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q if q[0] >= 0 else -q


def yaw_quat(yaw: np.ndarray) -> np.ndarray:
    z = np.zeros_like(yaw)
    return np.stack([np.cos(yaw / 2), z, z, np.sin(yaw / 2)], -1)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def to_path_frame(pos_xy: np.ndarray, yaw: np.ndarray, p_world: np.ndarray) -> np.ndarray:
    """World points (n, ..., 3) in the path frames (pos_xy (n, 2), yaw (n,))."""
    shape = (-1,) + (1,) * (p_world.ndim - 2)
    c, s = np.cos(yaw).reshape(shape), np.sin(yaw).reshape(shape)
    dx = p_world[..., 0] - pos_xy[:, 0].reshape(shape)
    dy = p_world[..., 1] - pos_xy[:, 1].reshape(shape)
    return np.stack([c * dx + s * dy, -s * dx + c * dy, p_world[..., 2]], -1)


def vec_to_path(yaw: np.ndarray, v: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], v[:, 2]], -1)


def rot_matrix(quat: np.ndarray) -> np.ndarray:
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, quat)
    return R.reshape(3, 3)


def canonical(q: np.ndarray) -> np.ndarray:
    """Quaternions with w >= 0 (the same rotation; neighbours then interpolate without flips)."""
    return np.where(q[..., :1] < 0, -q, q)

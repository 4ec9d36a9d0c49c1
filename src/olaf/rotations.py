"""Batched rotation helpers (torch, MuJoCo's (w, x, y, z) order, any leading shape), shared by the
reference generator, the environment and its terms."""

from __future__ import annotations

import math

import torch


def wrap_angle(a: torch.Tensor) -> torch.Tensor:
    """Angle in [-pi, pi)."""
    return torch.remainder(a + math.pi, 2 * math.pi) - math.pi


def quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        dim=-1,
    )


def quat_conj(q: torch.Tensor) -> torch.Tensor:
    # no new_tensor([1, -1, -1, -1]): a host-to-device copy each call would sync the GPU
    return torch.cat((q[..., :1], -q[..., 1:]), dim=-1)


def quat_from_yaw(yaw: torch.Tensor) -> torch.Tensor:
    z = torch.zeros_like(yaw)
    return torch.stack((torch.cos(yaw / 2), z, z, torch.sin(yaw / 2)), dim=-1)


def quat_from_rpy(roll: torch.Tensor, pitch: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """q = qz(yaw) qy(pitch) qx(roll) (intrinsic z-y-x Euler angles)."""
    z = torch.zeros_like(roll)
    qx = torch.stack((torch.cos(roll / 2), torch.sin(roll / 2), z, z), dim=-1)
    qy = torch.stack((torch.cos(pitch / 2), z, torch.sin(pitch / 2), z), dim=-1)
    return quat_mul(quat_from_yaw(yaw), quat_mul(qy, qx))


def quat_apply(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4)."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * torch.cross(u, v, dim=-1)
    return v + w * t + torch.cross(u, t, dim=-1)


def yaw_of_quat(q: torch.Tensor) -> torch.Tensor:
    """Heading of the body x axis projected on the ground plane."""
    w, x, y, z = q.unbind(-1)
    return torch.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def rotate_z(v: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Rotate the xy part of vectors (..., 2 or 3) by yaw (...) about the vertical axis."""
    c, s = torch.cos(yaw), torch.sin(yaw)
    x, y = v[..., 0], v[..., 1]
    out = torch.stack((c * x - s * y, s * x + c * y), dim=-1)
    return torch.cat((out, v[..., 2:]), dim=-1)


def quat_normalize(q: torch.Tensor) -> torch.Tensor:
    return q / q.norm(dim=-1, keepdim=True).clamp_min(1e-12)


def quat_to_rotvec(q: torch.Tensor) -> torch.Tensor:
    """Rotation vector (axis * angle, angle in [0, pi]) of unit quaternions."""
    q = torch.where(q[..., :1] < 0, -q, q)
    s = q[..., 1:].norm(dim=-1, keepdim=True)
    angle = 2 * torch.atan2(s, q[..., :1])
    # angle / s -> 2 as s -> 0; the series keeps the gradient finite near identity
    scale = torch.where(s > 1e-8, angle / s.clamp_min(1e-12), 2.0 + s * s / 3.0)
    return q[..., 1:] * scale


def quat_box_minus(q: torch.Tensor, q_ref: torch.Tensor) -> torch.Tensor:
    """q [-] q_ref: the SO(3) log map of q_ref^-1 q, a rotation vector in q_ref's frame."""
    return quat_to_rotvec(quat_mul(quat_conj(q_ref), q))


def quat_apply_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Express world vectors v in the frame of q."""
    return quat_apply(quat_conj(q), v)


def canonical_quat(q: torch.Tensor) -> torch.Tensor:
    """The one of q, -q with w >= 0 (observations should not jump between the two)."""
    return torch.where(q[..., :1] < 0, -q, q)

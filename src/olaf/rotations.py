"""Batched rotation helpers (torch, MuJoCo's (w, x, y, z) order, any leading shape), shared by the
reference generator, the environment and its terms."""

from __future__ import annotations

import math

import torch


def wrap_angle(a: torch.Tensor) -> torch.Tensor:
    """Angle in [-pi, pi)."""
    return torch.remainder(a + math.pi, 2 * math.pi) - math.pi


def _constant(values: tuple, like: torch.Tensor, dtype=None) -> torch.Tensor:
    """A small constant on ``like``'s device (in its dtype unless given), made once per values,
    device and dtype: made per call it would be a copy from the host every call, which a CUDA
    graph cannot record."""
    key = (values, like.device, dtype or like.dtype)
    t = _CONSTANTS.get(key)
    if t is None:
        with torch.inference_mode(False):  # made under inference mode, autograd could not use it
            t = _CONSTANTS[key] = torch.tensor(values, device=like.device, dtype=key[2])
    return t


_CONSTANTS: dict = {}

# quat_mul(a, b) = L(a) b, with L(a) the 4x4 matrix of left multiplication by a: each entry is
# one of a's components, signed. Row-major, which component of a and which sign:
_LEFT_COMPONENT = (0, 1, 2, 3, 1, 0, 3, 2, 2, 3, 0, 1, 3, 2, 1, 0)
_LEFT_SIGN = (1, -1, -1, -1, 1, 1, -1, 1, 1, 1, 1, -1, 1, -1, 1, 1)
_CONJ_SIGN = (1, -1, -1, -1)


def quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """The Hamilton product a b (broadcasting over leading dimensions). As L(a) b: four
    kernels (gather, sign, product, sum) where the sixteen products and twelve sums written out
    are about thirty, and a walking step multiplies quaternions several times per world."""
    left = a.index_select(-1, _constant(_LEFT_COMPONENT, a, torch.long))
    left = left * _constant(_LEFT_SIGN, a)
    left = left.unflatten(-1, (4, 4))
    return (left * b.unsqueeze(-2)).sum(-1)


def quat_conj(q: torch.Tensor) -> torch.Tensor:
    return q * _constant(_CONJ_SIGN, q)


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

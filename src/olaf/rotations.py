"""Batched rotation helpers shared by the environment and its terms (MuJoCo's (w, x, y, z))."""

from __future__ import annotations

import torch

from olaf.reference.rotations import (  # noqa: F401  (re-exported: one place to import from)
    quat_apply,
    quat_conj,
    quat_from_rpy,
    quat_from_yaw,
    quat_mul,
    quat_normalize,
    quat_to_rotvec,
    rotate_z,
    wrap_angle,
    yaw_of_quat,
)


def quat_box_minus(q: torch.Tensor, q_ref: torch.Tensor) -> torch.Tensor:
    """q [-] q_ref: the SO(3) log map of q_ref^-1 q, a rotation vector in q_ref's frame."""
    return quat_to_rotvec(quat_mul(quat_conj(q_ref), q))


def quat_apply_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Express world vectors v in the frame of q."""
    return quat_apply(quat_conj(q), v)


def canonical_quat(q: torch.Tensor) -> torch.Tensor:
    """The one of q, -q with w >= 0 (observations should not jump between the two)."""
    return torch.where(q[..., :1] < 0, -q, q)

"""The path frame p_PF = (x, y, yaw) per world (paper, "Reinforcement Learning"; BDX).

Walking: the frame advances by integrating the commanded path velocity (vx, vy, yaw rate, given in
the path frame). Standing: it converges smoothly toward the midpoint and mean heading of the feet.
Always: it is projected back to a bounded distance (position and yaw) from the torso, so it never
runs away from a robot that lags. All functions are batched over worlds (tensors of shape (N, ...)).
"""

from __future__ import annotations

import math

import torch

from olaf.reference.params import PathFrameParams
from olaf.rotations import (
    quat_conj,
    quat_from_yaw,
    quat_mul,
    rotate_z,
    wrap_angle,
    yaw_of_quat,
)


def integrate_walking(state: torch.Tensor, v_path: torch.Tensor, dt: float) -> torch.Tensor:
    """Advance (N, 3) frames by the path-frame twist (N, 3) = (vx, vy, yaw rate) over dt.

    Exact for a constant twist (the frame moves on a circular arc), so the frame after k steps is
    the one the walk cycle was generated along, whatever dt is.
    """
    yaw = state[:, 2]
    dyaw = v_path[:, 2] * dt
    # displacement = R(yaw) * v dt * sinc(dyaw/2) rotated by dyaw/2 (arc chord)
    half = 0.5 * dyaw
    sinc = torch.where(half.abs() > 1e-6, torch.sin(half) / half.where(half.abs() > 1e-6, 1.0), 1.0)
    chord = v_path[:, :2] * (dt * sinc)[:, None]
    dxy = rotate_z(chord, yaw + half)
    return torch.stack(
        (state[:, 0] + dxy[:, 0], state[:, 1] + dxy[:, 1], wrap_angle(yaw + dyaw)), 1
    )


def converge_standing(
    state: torch.Tensor,
    target_xy: torch.Tensor,
    target_yaw: torch.Tensor,
    dt: float,
    time_constant: float,
) -> torch.Tensor:
    """First-order convergence toward (target_xy, target_yaw) with the given time constant."""
    alpha = 1.0 - math.exp(-dt / time_constant)
    xy = state[:, :2] + alpha * (target_xy - state[:, :2])
    yaw = state[:, 2] + alpha * wrap_angle(target_yaw - state[:, 2])
    return torch.cat((xy, wrap_angle(yaw)[:, None]), 1)


def clamp_to_torso(
    state: torch.Tensor,
    torso_xy: torch.Tensor,
    torso_yaw: torch.Tensor,
    max_distance: float,
    max_yaw: float,
) -> torch.Tensor:
    """Project frames back to within max_distance (m) and max_yaw (rad) of the torso."""
    d = state[:, :2] - torso_xy
    n = d.norm(dim=1, keepdim=True)
    d = d * torch.clamp(max_distance / n.clamp_min(1e-12), max=1.0)
    dyaw = wrap_angle(state[:, 2] - torso_yaw).clamp(-max_yaw, max_yaw)
    return torch.cat((torso_xy + d, wrap_angle(torso_yaw + dyaw)[:, None]), 1)


def feet_midpoint_heading(
    foot_pos: torch.Tensor, foot_quat: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Midpoint (N, 2) and mean heading (N,) of the two feet, from foot site poses (N, 2, 3/4).

    The heading is the circular mean of the two foot yaws (both foot sites face forward)."""
    mid = foot_pos[:, :, :2].mean(dim=1)
    yaw = yaw_of_quat(foot_quat)
    heading = torch.atan2(torch.sin(yaw).sum(1), torch.cos(yaw).sum(1))
    return mid, heading


def step_path_frame(
    state: torch.Tensor,
    walking: torch.Tensor | bool,
    v_path: torch.Tensor | None,
    foot_pos: torch.Tensor | None,
    foot_quat: torch.Tensor | None,
    torso_pos: torch.Tensor,
    torso_quat: torch.Tensor,
    dt: float,
    params: PathFrameParams,
) -> torch.Tensor:
    """One path-frame update for all worlds: walking worlds integrate v_path, standing worlds
    converge to the feet; then every frame is clamped to its torso.

    ``walking``: a bool mask (N,), or one bool when all worlds alike walk or stand (a task's
    worlds do): then only that update is computed, and walking needs no feet (None)."""
    if isinstance(walking, bool):
        if walking:
            assert v_path is not None
            new = integrate_walking(state, v_path, dt)
        else:
            assert foot_pos is not None and foot_quat is not None
            mid, heading = feet_midpoint_heading(foot_pos, foot_quat)
            new = converge_standing(state, mid, heading, dt, params.time_constant)
    else:
        assert v_path is not None and foot_pos is not None and foot_quat is not None
        walked = integrate_walking(state, v_path, dt)
        mid, heading = feet_midpoint_heading(foot_pos, foot_quat)
        stood = converge_standing(state, mid, heading, dt, params.time_constant)
        new = torch.where(walking[:, None], walked, stood)
    return clamp_to_torso(
        new, torso_pos[:, :2], yaw_of_quat(torso_quat), params.max_distance, params.max_yaw
    )


def reset_path_frame(torso_pos: torch.Tensor, torso_quat: torch.Tensor) -> torch.Tensor:
    """A frame under the torso with its heading (for episode resets)."""
    return torch.cat((torso_pos[:, :2], yaw_of_quat(torso_quat)[:, None]), 1)


# --- quantities relative to the path frame (superscript P in the paper) ---------------------------


def frame_quat(state: torch.Tensor) -> torch.Tensor:
    """The path frame's orientation as a quaternion (N, 4)."""
    return quat_from_yaw(state[:, 2])


def _origin(state: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    """The frames' origins (x, y, 0), shaped to add to or subtract from positions like ``like``
    (N, ..., 3)."""
    shape = (-1,) + (1,) * (like.dim() - 2) + (3,)
    return torch.nn.functional.pad(state[:, :2], (0, 1)).view(shape)


def pos_to_path(state: torch.Tensor, pos_w: torch.Tensor) -> torch.Tensor:
    """World positions (N, ..., 3) in the path frame (its origin is on the ground, z = 0)."""
    return vec_to_path(state, pos_w - _origin(state, pos_w))


def pos_to_world(state: torch.Tensor, pos_p: torch.Tensor) -> torch.Tensor:
    return vec_to_world(state, pos_p) + _origin(state, pos_p)


def vec_to_path(state: torch.Tensor, vec_w: torch.Tensor) -> torch.Tensor:
    """World-frame vectors (velocities) (N, ..., 3) expressed in the path frame's axes."""
    shape = (-1,) + (1,) * (vec_w.dim() - 2)
    return rotate_z(vec_w, -state[:, 2].view(shape))


def vec_to_world(state: torch.Tensor, vec_p: torch.Tensor) -> torch.Tensor:
    shape = (-1,) + (1,) * (vec_p.dim() - 2)
    return rotate_z(vec_p, state[:, 2].view(shape))


def quat_to_path(state: torch.Tensor, quat_w: torch.Tensor) -> torch.Tensor:
    """World orientations (N, 4) relative to the path frame."""
    return quat_mul(quat_conj(frame_quat(state)), quat_w)


def quat_to_world(state: torch.Tensor, quat_p: torch.Tensor) -> torch.Tensor:
    return quat_mul(frame_quat(state), quat_p)


def torso_in_path_frame(
    state: torch.Tensor,
    torso_pos: torch.Tensor,
    torso_quat: torch.Tensor,
    lin_vel_w: torch.Tensor | None = None,
    ang_vel_w: torch.Tensor | None = None,
) -> dict[str, torch.Tensor]:
    """Torso position, orientation and (world-frame) velocities expressed relative to the path
    frame: the p^P, theta^P, v^P, omega^P of the paper's observation and reward terms."""
    # one rotation by -yaw for the position and both velocities: the step reads them every step
    # (twice when worlds reset), and one rotation of three vectors is a third of the kernels
    given = {"lin_vel": lin_vel_w, "ang_vel": ang_vel_w}
    vectors = {"pos": torso_pos - _origin(state, torso_pos)}
    vectors |= {name: v for name, v in given.items() if v is not None}
    rotated = vec_to_path(state, torch.stack(list(vectors.values()), 1))
    out = dict(zip(vectors, rotated.unbind(1), strict=True))
    out["quat"] = quat_to_path(state, torso_quat)
    return out

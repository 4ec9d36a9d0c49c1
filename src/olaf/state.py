"""The measured robot: the one typed state that observations, rewards and terminations read.

``RobotState`` is filled after every physics step by ``measure_state`` from the simulator's
views and per-substep accumulators, with the torso expressed relative to the path frame (the
paper's superscript P) and in its own frame (R). Its fields are documented here once; a term
that needs a new quantity adds a field here and a line to ``measure_state``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from olaf.reference import path_frame as pf
from olaf.rotations import quat_apply, quat_apply_inverse


@dataclass
class RobotState:
    """The measured robot after a step (what observations and rewards read)."""

    torso_pos_w: torch.Tensor
    torso_quat_w: torch.Tensor
    torso_lin_vel_w: torch.Tensor
    torso_ang_vel_w: torch.Tensor
    torso_pos_p: torch.Tensor  # relative to the path frame (superscript P)
    torso_quat_p: torch.Tensor
    torso_lin_vel_p: torch.Tensor
    torso_ang_vel_p: torch.Tensor
    torso_lin_vel_b: torch.Tensor  # in the root frame (superscript R)
    torso_ang_vel_b: torch.Tensor
    q: torch.Tensor  # backbone joints, actuator order (legs, neck)
    qd: torch.Tensor
    qdd: torch.Tensor
    torque_sq: torch.Tensor  # mean over substeps of tau^2
    temperature: torch.Tensor
    temperature_clipped: torch.Tensor
    temperature_rate_clipped: torch.Tensor  # thermal model's dT/dt at the clipped temperature
    foot_contact: torch.Tensor  # (N, 2) bool, any substep
    foot_foot_contact: torch.Tensor
    foot_dvz_sq_clipped: torch.Tensor  # (N, 2) sum over substeps of min(dv_z^2, dv_max^2)
    foot_pos_w: torch.Tensor  # (N, 2, 3) sole sites
    foot_height: torch.Tensor  # (N, 2) above the terrain


def measure_state(env) -> RobotState:
    """The state of every world after a step. ``env``: an OlafEnv, or the runtime's view of one
    C MuJoCo world (``olaf.runtime.observation``), which holds the same attributes.

    ``qdd`` differences the joint velocities against ``env.qd_previous`` (the last step's)."""
    v, acc = env.sim.views, env.sim.accum
    pos, quat = v.qpos[:, 0:3], v.qpos[:, 3:7]
    lin_w = v.qvel[:, 0:3]
    ang_b = v.qvel[:, 3:6]  # MuJoCo's free joint: angular velocity in the body frame
    ang_w = quat_apply(quat, ang_b)
    rel = pf.torso_in_path_frame(env.path_frame, pos, quat, lin_w, ang_w)
    qd = v.qvel[:, env.backbone_dof_ids]
    lo, hi = env.cfg.thermal.clip
    temperature = v.temperature
    t_clip = temperature.clamp(lo, hi)
    th = env.thermal_model
    rate_clip = -th["alpha"] * (t_clip - th["T_ambient"]) + th["beta"] * acc.torque_sq_mean
    feet = v.site_xpos[:, env.foot_sites]
    return RobotState(
        torso_pos_w=pos,
        torso_quat_w=quat,
        torso_lin_vel_w=lin_w,
        torso_ang_vel_w=ang_w,
        torso_pos_p=rel["pos"],
        torso_quat_p=rel["quat"],
        torso_lin_vel_p=rel["lin_vel"],
        torso_ang_vel_p=rel["ang_vel"],
        torso_lin_vel_b=quat_apply_inverse(quat, lin_w),
        torso_ang_vel_b=ang_b,
        q=v.qpos[:, env.backbone_qpos],
        qd=qd,
        qdd=(qd - env.qd_previous) / env.dt,
        torque_sq=acc.torque_sq_mean,
        temperature=temperature,
        temperature_clipped=t_clip,
        temperature_rate_clipped=rate_clip,
        foot_contact=acc.foot_contact.bool(),
        foot_foot_contact=acc.foot_foot_contact.bool(),
        foot_dvz_sq_clipped=acc.foot_dvz_sq_clipped,
        foot_pos_w=feet,
        foot_height=feet[..., 2] - env.terrain.height_at(feet[..., :2]),
    )

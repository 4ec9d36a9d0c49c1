"""Observation terms: the paper's proprioceptive state s_t, the control input g_t, and the
critic's privileged extras. Each returns (num_envs, k)."""

from __future__ import annotations

import math

import torch

from olaf.rotations import canonical_quat
from olaf.terms.selection import JointIds

# ---------------------------------------------------------------------------------------------
# s_t = (p^P, theta^P, v^R, omega^R, q, qd, a_{t-1}, a_{t-2}, T, phi)


def torso_position_path(env) -> torch.Tensor:
    """p^P: torso position relative to the path frame (m)."""
    return env.state.torso_pos_p


def torso_orientation_path(env) -> torch.Tensor:
    """theta^P: torso orientation relative to the path frame, quaternion with w >= 0."""
    return canonical_quat(env.state.torso_quat_p)


def torso_linear_velocity_root(env) -> torch.Tensor:
    """v^R: torso linear velocity in the root (torso) frame (m/s)."""
    return env.state.torso_lin_vel_b


def torso_angular_velocity_root(env) -> torch.Tensor:
    """omega^R: torso angular velocity in the root frame (rad/s), as an IMU measures it."""
    return env.state.torso_ang_vel_b


def joint_position(env) -> torch.Tensor:
    """q: backbone joint positions relative to the default pose (rad)."""
    return env.state.q - env.q_default


def joint_velocity(env) -> torch.Tensor:
    return env.state.qd


def previous_actions(env) -> torch.Tensor:
    """(a_{t-1}, a_{t-2}) as seen when choosing a_t: the last two actions applied."""
    return torch.cat((env.actions.current, env.actions.previous), dim=1)


def temperature(env, joints: JointIds) -> torch.Tensor:
    """T of the selected actuators (the paper: the neck's), clipped to the training range and
    mapped to [-1, 1]."""
    lo, hi = env.cfg.thermal.clip
    t = env.state.temperature_clipped[:, joints]
    return (t - 0.5 * (lo + hi)) / (0.5 * (hi - lo))


def gait_phase(env) -> torch.Tensor:
    """phi as (sin 2 pi phi, cos 2 pi phi): continuous across the wrap at 1."""
    a = 2.0 * math.pi * env.phase
    return torch.stack((torch.sin(a), torch.cos(a)), dim=1)


def control_input(env) -> torch.Tensor:
    """g_t: standing (neck targets, torso roll/pitch/yaw, torso height); walking (neck
    targets, path velocity vx, vy, yaw rate)."""
    return env.commands.command


# ---------------------------------------------------------------------------------------------
# Privileged (critic only)


def friction(env) -> torch.Tensor:
    """The foot-ground friction coefficient of each world."""
    return env.privileged.friction[:, None]


def body_mass_offsets(env) -> torch.Tensor:
    """Torso and head mass changes (kg) and torso centre-of-mass shift (m) from randomization."""
    return env.privileged.mass_com


def actuator_scales(env) -> torch.Tensor:
    """Per-joint kp, kd and torque-limit scales of the randomized actuators."""
    return env.privileged.actuator_scales


def external_force(env) -> torch.Tensor:
    """Force and torque on the torso (N, N m) during the step about to be taken (the push and
    the disturbance events just chose), world axes, scaled to ~1."""
    return env.wrenches.torso_upcoming() / env.wrench_scale


def foot_contact(env) -> torch.Tensor:
    return env.state.foot_contact.float()


def foot_height(env) -> torch.Tensor:
    """Height of each sole above the terrain under it (m)."""
    return env.state.foot_height


def terrain_heights(env) -> torch.Tensor:
    """Terrain height samples around the feet and under the torso, relative to the torso (m)."""
    return env.terrain_height_samples()


def reference_error(env) -> torch.Tensor:
    """Joint tracking error q - q_hat (rad): the critic sees what the reward is about."""
    return env.state.q - env.ref.joint_pos

"""Reward terms of the paper's Table II, one function each.

Each term returns the table's expression for every world, shape (num_envs,): imitation terms are
positive (exp kernels, contact, survival), regularisation and limit terms are negative penalties.
The reward manager multiplies each by its Table III weight (all positive) and by the policy step
dt, and sums. The math is in small pure functions on tensors (``*_penalty``, ``exp_kernel``) so
tests can check them against hand-computed values; the ``(env, **params)`` wrappers only pick the
quantities out of the environment.

Which quantities: ``env.state`` holds the measured robot (torso pose and velocities relative to
the path frame, backbone joint positions, velocities, accelerations, torques, temperatures, foot
contacts and the per-substep accumulators of the simulator); ``env.ref`` holds the kinematic
target x_t of the same step; ``env.actions`` holds a_t, a_{t-1}, a_{t-2}.
"""

from __future__ import annotations

import torch

from olaf.rotations import quat_box_minus
from olaf.terms.selection import JointIds

# ---------------------------------------------------------------------------------------------
# Pure functions


def exp_kernel(error_sq: torch.Tensor, scale: float) -> torch.Tensor:
    """exp(-scale * ||e||^2): 1 on the reference, falling off with the squared error."""
    return torch.exp(-scale * error_sq)


def squared_norm(x: torch.Tensor) -> torch.Tensor:
    return torch.sum(torch.square(x), dim=-1)


def thermal_cbf_penalty(
    temperature: torch.Tensor, temperature_rate: torch.Tensor, t_max: float, gamma: float
) -> torch.Tensor:
    """-|| min(-dT/dt + gamma (T_max - T), 0) ||_1 over actuators (paper eq. temp_cbf).

    Zero while the barrier condition holds: below T_max any rate up to gamma (T_max - T) is
    allowed; above it the temperature must fall at least that fast.
    """
    violation = torch.clamp(-temperature_rate + gamma * (t_max - temperature), max=0.0)
    return -torch.sum(torch.abs(violation), dim=-1)


def joint_limit_cbf_penalty(
    q: torch.Tensor,
    qd: torch.Tensor,
    q_min: torch.Tensor,
    q_max: torch.Tensor,
    margin: float,
    gamma: float,
) -> torch.Tensor:
    """Lower plus upper joint-limit CBF violations (paper eq. joint_cbf_condition), summed."""
    lower = torch.clamp(qd + gamma * (q - (q_min + margin)), max=0.0)
    upper = torch.clamp(-qd + gamma * ((q_max - margin) - q), max=0.0)
    return -(torch.sum(torch.abs(lower), dim=-1) + torch.sum(torch.abs(upper), dim=-1))


# ---------------------------------------------------------------------------------------------
# Imitation


def torso_position_xy(env, scale: float = 200.0) -> torch.Tensor:
    err = env.state.torso_pos_p[:, :2] - env.ref.torso_pos[:, :2]
    return exp_kernel(squared_norm(err), scale)


def torso_orientation(env, scale: float = 20.0) -> torch.Tensor:
    err = quat_box_minus(env.state.torso_quat_p, env.ref.torso_quat)
    return exp_kernel(squared_norm(err), scale)


def linear_velocity_xy(env, scale: float = 8.0) -> torch.Tensor:
    err = env.state.torso_lin_vel_p[:, :2] - env.ref.torso_lin_vel[:, :2]
    return exp_kernel(squared_norm(err), scale)


def linear_velocity_z(env, scale: float = 8.0) -> torch.Tensor:
    err = env.state.torso_lin_vel_p[:, 2] - env.ref.torso_lin_vel[:, 2]
    return exp_kernel(torch.square(err), scale)


def angular_velocity_xy(env, scale: float = 2.0) -> torch.Tensor:
    err = env.state.torso_ang_vel_p[:, :2] - env.ref.torso_ang_vel[:, :2]
    return exp_kernel(squared_norm(err), scale)


def angular_velocity_z(env, scale: float = 2.0) -> torch.Tensor:
    err = env.state.torso_ang_vel_p[:, 2] - env.ref.torso_ang_vel[:, 2]
    return exp_kernel(torch.square(err), scale)


def joint_position(env, joints: JointIds) -> torch.Tensor:
    """-||q - q_hat||^2 over the selected joints (Table II: leg and neck joint positions)."""
    return -squared_norm(env.state.q[:, joints] - env.ref.joint_pos[:, joints])


def joint_velocity(env, joints: JointIds) -> torch.Tensor:
    return -squared_norm(env.state.qd[:, joints] - env.ref.joint_vel[:, joints])


def contact(env) -> torch.Tensor:
    """Number of feet whose ground contact matches the reference's c_L, c_R."""
    match = env.state.foot_contact == (env.ref.contact > 0.5)
    return match.float().sum(dim=-1)


def survival(env) -> torch.Tensor:
    """1 for every step the robot is still up: not on the step that ends in a failure (the
    terminations are computed before the rewards), so a fall costs the step it happens in."""
    return (~env.terminations.terminated).float()


# ---------------------------------------------------------------------------------------------
# Regularisation


def joint_torques(env) -> torch.Tensor:
    """-||tau||^2 of the applied backbone torques, averaged over the step's physics substeps."""
    return -torch.sum(env.state.torque_sq, dim=-1)


def joint_acceleration(env) -> torch.Tensor:
    return -squared_norm(env.state.qdd)


# The paper's a_t are PD position targets, so the action rate and acceleration are measured on
# the targets in radians: the policy's unit action times the action scale. (On the raw unit
# actions they would be 1/scale^2 = 4x larger, and under the initial exploration noise the
# penalties alone would outweigh the survival reward, which teaches a policy to fall early.)
def action_rate(env, joints: JointIds) -> torch.Tensor:
    a, s = env.actions, env.action_scale[joints]
    return -squared_norm(s * (a.current[:, joints] - a.previous[:, joints]))


def action_acceleration(env, joints: JointIds) -> torch.Tensor:
    a, s, i = env.actions, env.action_scale[joints], joints
    return -squared_norm(s * (a.current[:, i] - 2.0 * a.previous[:, i] + a.before_previous[:, i]))


# ---------------------------------------------------------------------------------------------
# Limits


def temperature_barrier(
    env, joints: JointIds, t_max: float | None = None, gamma: float = 0.312
) -> torch.Tensor:
    """Thermal CBF on the selected actuators (the paper: the neck's), on temperatures clipped
    as the policy sees them.

    ``t_max``: the task's ``thermal.T_max`` (80 degC, paper Table I) unless given here.

    dT/dt comes from the thermal model at the clipped temperature with the step's mean tau^2, so
    at the upper clip (85 degC) and tau = 0 the condition holds exactly when gamma <= 0.312.
    """
    temperature = env.state.temperature_clipped[:, joints]
    rate = env.state.temperature_rate_clipped[:, joints]
    limit = env.cfg.thermal.T_max if t_max is None else t_max
    return thermal_cbf_penalty(temperature, rate, limit, gamma)


def joint_limits(env, margin: float = 0.1, gamma: float = 20.0) -> torch.Tensor:
    s = env.state
    return joint_limit_cbf_penalty(
        s.q, s.qd, env.joint_limits[:, 0], env.joint_limits[:, 1], margin, gamma
    )


def foot_foot_collision(env) -> torch.Tensor:
    return -env.state.foot_foot_contact.float()


# ---------------------------------------------------------------------------------------------
# Impact reduction


IMPACT_A_MAX = 100.0  # m/s^2: impact_reduction's saturation where a config gives none


class ImpactReduction:
    """-sum over feet of min(dv_z^2, dv_max^2) (Table II), with dv_z read as the sole's vertical
    velocity *rate* between consecutive simulation steps: -sum over feet of the mean over the
    step's substeps k of min(a_k^2, a_max^2), a_k = dv_k / dt (m/s^2).

    Why a rate: Table II's caption penalizes "large foot velocity rates", and only a rate gives
    the term a size at Table III's weight (2.5e-3). Taken as a velocity change in m/s per 600 Hz
    substep it is about 1e-6 of the survival reward and could not change a gait. As a rate, a
    swing's 10-30 m/s^2 cost 1-10 % of survival on a step and a hard touchdown more. ``a_max``
    saturates each substep's rate (the contact solver's occasional spikes, as the paper says);
    the simulator accumulates the saturated squared velocity changes, sum_k min(dv_k^2,
    (a_max dt)^2), so the mean squared rate is that sum / (dt^2 * substeps): Table II's sum
    over the substeps times 1 / (dt^2 * substeps) = 30,000 at 600 Hz and 12 substeps, i.e.
    Table III's weight 2.5e-3 acts as 75 on the literal per-physics-step form.

    A class: the saturation is the simulator's (it clips inside the substeps), set once when
    the task is built.
    """

    def __init__(self, env, a_max: float = IMPACT_A_MAX):
        sim = env.sim
        sim.set_impact_dv_max(a_max * sim.physics_dt)
        self.per_step = sim.physics_dt**2 * sim.decimation

    def __call__(self, env) -> torch.Tensor:
        return -torch.sum(env.state.foot_dvz_sq_clipped, dim=-1) / self.per_step

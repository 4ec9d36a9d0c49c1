"""Event terms: domain randomization, pushes and disturbance forces (paper "Training": noise on
the actor's observations and randomized disturbance forces; BDX's pushes and costume forces).

Every function is ``(env, env_ids, **params)`` and writes ABSOLUTE values computed from the
stored defaults, so repeated resets never compound. ``env_ids`` is a selection of worlds
(``olaf.worlds``): indices, or a bool mask for which the values are drawn for every world and
the mask picks (how the step resets and fires interval events without a host sync). Model
fields are written without updating the derived constants; the environment recomputes them once
after all reset events. Ranges are (low, high), sampled uniformly per world (and per joint where
it says so).
"""

from __future__ import annotations

import torch

from olaf import worlds as W


def randomize_friction(env, env_ids, friction=(0.4, 1.2)) -> None:
    """Sliding friction of the floor and the foot spheres (MuJoCo takes the larger of a pair's,
    so setting both makes mu the contact's)."""
    sim, geoms = env.sim, env.friction_geom_ids
    n = W.count(env_ids)
    mu = W.uniform(n, friction, env.device)
    values = sim.field_default("geom_friction")[geoms].expand(n, -1, -1).clone()
    values[..., 0] = mu[:, None]
    sim.set_field("geom_friction", env_ids, values, element_ids=geoms, update_constants=False)
    W.assign(env.privileged.friction, env_ids, mu)


def randomize_masses(
    env, env_ids, torso_added_kg=(-1.0, 1.0), head_scale=(0.9, 1.1), torso_com_shift_m=0.02
) -> None:
    """Torso payload, head mass (costume, hair, magnets) and the torso's centre of mass."""
    sim, n, dev = env.sim, W.count(env_ids), env.device
    torso, head = env.robot.body_id("torso"), env.robot.body_id("head")
    mass0 = sim.field_default("body_mass")
    d_torso = W.uniform(n, torso_added_kg, dev)
    s_head = W.uniform(n, head_scale, dev)
    masses = torch.stack((mass0[torso] + d_torso, mass0[head] * s_head), dim=1)
    sim.set_field("body_mass", env_ids, masses, element_ids=[torso, head], update_constants=False)
    shift = W.uniform((n, 3), (-torso_com_shift_m, torso_com_shift_m), dev)
    ipos = sim.field_default("body_ipos")[torso] + shift
    sim.set_field(
        "body_ipos", env_ids, ipos[:, None, :], element_ids=[torso], update_constants=False
    )
    offsets = torch.cat((d_torso[:, None], (mass0[head] * (s_head - 1.0))[:, None], shift), dim=1)
    W.assign(env.privileged.mass_com, env_ids, offsets)


def randomize_actuators(
    env,
    env_ids,
    kp=(0.9, 1.1),
    kd=(0.8, 1.2),
    tau_max=(0.9, 1.05),
    armature=(0.8, 1.2),
    damping=(0.8, 1.2),
    frictionloss=(0.5, 1.5),
) -> None:
    """PD gains, motor strength (torque limit), reflected inertia and joint friction, each
    scaled per joint and world around its nominal value."""
    sim, n, dev = env.sim, W.count(env_ids), env.device
    nj = env.num_actions
    scales = {}
    for name, bounds in (("kp", kp), ("kd", kd), ("tau_max", tau_max)):
        scales[name] = W.uniform((n, nj), bounds, dev)
        sim.set_field(name, env_ids, sim.field_default(name) * scales[name])
    dofs = env.backbone_dof_ids
    for field, bounds in (
        ("dof_armature", armature),
        ("dof_damping", damping),
        ("dof_frictionloss", frictionloss),
    ):
        s = W.uniform((n, nj), bounds, dev)
        values = sim.field_default(field)[dofs] * s
        sim.set_field(field, env_ids, values, element_ids=dofs, update_constants=False)
    W.assign(
        env.privileged.actuator_scales,
        env_ids,
        torch.cat([scales[k] for k in ("kp", "kd", "tau_max")], dim=1),
    )


def randomize_thermal(
    env, env_ids, alpha=(0.9, 1.1), beta=(0.85, 1.15), T_ambient_offset=(-3.0, 3.0)
) -> None:
    """The thermal model's coefficients: the fit is uncertain, the room temperature varies."""
    sim, n, dev = env.sim, W.count(env_ids), env.device
    nj = env.num_actions
    for name, bounds in (("thermal_alpha", alpha), ("thermal_beta", beta)):
        sim.set_field(name, env_ids, sim.field_default(name) * W.uniform((n, nj), bounds, dev))
    offset = W.uniform((n, 1), T_ambient_offset, dev)
    sim.set_field("thermal_T_ambient", env_ids, sim.field_default("thermal_T_ambient") + offset)


def initial_temperatures(env, env_ids, neck=(45.0, 88.0), legs=(35.0, 60.0)) -> None:
    """Start temperatures: the neck spans (and exceeds) the clip range so the policy learns to
    act hot; the legs start warm."""
    n, dev = W.count(env_ids), env.device
    t = W.uniform((n, env.num_actions), legs, dev)
    t[:, env.index.neck] = W.uniform((n, len(env.index.neck)), neck, dev)
    W.assign(env.sim.views.temperature, env_ids, t)


def push_torso(env, env_ids, force_N=(90.0, 150.0), torque_Nm=(0.0, 15.0), duration_s=0.1) -> None:
    """A large horizontal shove on the torso for a short time (BDX: 90-150 N, 0-15 N m, 0.1 s)."""
    n, dev = W.count(env_ids), env.device
    heading = W.uniform(n, (-torch.pi, torch.pi), dev)
    mag = W.uniform(n, force_N, dev)
    force = torch.stack(
        (mag * torch.cos(heading), mag * torch.sin(heading), torch.zeros_like(mag)), 1
    )
    axis = torch.nn.functional.normalize(torch.randn(n, 3, device=dev), dim=1)
    torque = axis * W.uniform((n, 1), torque_Nm, dev)
    W.assign(env.wrenches.push, env_ids, torch.cat((force, torque), dim=1))
    W.assign(env.wrenches.push_time_left, env_ids, duration_s)


def disturbance_forces(env, env_ids, force_N=5.0, torque_Nm=0.25) -> None:
    """Small persistent forces on the torso, head and feet: the costume and skirt pulling."""
    n, dev = W.count(env_ids), env.device
    nb = len(env.wrenches.disturbance_bodies)
    f = W.uniform((n, nb, 3), (-force_N, force_N), dev)
    t = W.uniform((n, nb, 3), (-torque_Nm, torque_Nm), dev)
    W.assign(env.wrenches.disturbance, env_ids, torch.cat((f, t), dim=2))

"""What the environment reads of a simulator, as torch tensors: the state (``SimViews``: zero-copy
views of MuJoCo-Warp's arrays; ``NativeViews``: copies of C MuJoCo's state) and what the last
policy step gathered over its substeps (``StepAccumulators``, either backend).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import warp as wp


@dataclass
class SimViews:
    """Zero-copy torch views of the simulator state (world-major, SI units, MuJoCo conventions)."""

    qpos: torch.Tensor  # (nworld, nq)
    qvel: torch.Tensor  # (nworld, nv)
    ctrl: (
        torch.Tensor
    )  # (nworld, nu): backbone = torque written by the pipeline, show = servo targets
    show_targets: torch.Tensor  # (nworld, 10) view into ctrl: the show-function servo targets (rad)
    act: torch.Tensor
    xpos: torch.Tensor  # (nworld, nbody, 3)
    xquat: torch.Tensor  # (nworld, nbody, 4) w, x, y, z
    xmat: torch.Tensor  # (nworld, nbody, 3, 3)
    xipos: torch.Tensor
    site_xpos: torch.Tensor
    subtree_com: torch.Tensor  # (nworld, nbody, 3)
    cvel: (
        torch.Tensor
    )  # (nworld, nbody, 6): [omega; v] of each body at subtree_com of its root, world axes
    sensordata: torch.Tensor
    xfrc_applied: torch.Tensor  # (nworld, nbody, 6): [force; torque] at the body's CoM, world axes
    qfrc_applied: torch.Tensor
    time: torch.Tensor
    # Contacts of the last substep, all worlds in one buffer; valid rows are the first nacon[0].
    nacon: torch.Tensor
    contact_worldid: torch.Tensor
    contact_geom: torch.Tensor
    contact_dist: torch.Tensor
    contact_pos: torch.Tensor
    contact_frame: torch.Tensor
    # Actuator pipeline state (nworld, 15), backbone order.
    q_target: torch.Tensor  # the new policy targets (write with set_targets)
    q_target_prev: torch.Tensor
    filtered_target: torch.Tensor
    temperature: torch.Tensor  # degC
    # Health: sticky per world until reset.
    diverged: torch.Tensor  # (nworld,) bool
    diverged_step: torch.Tensor  # (nworld,) int: value of step_count when it was flagged
    step_count: torch.Tensor  # (1,) int: policy steps since construction


@dataclass
class NativeViews:
    """Torch (CPU, float32) copies of the state after the last step or reset (MuJoCo conventions,
    as ``olaf.sim.SimViews``)."""

    qpos: torch.Tensor  # (nworld, nq)
    qvel: torch.Tensor  # (nworld, nv)
    act: torch.Tensor  # (nworld, na): the backbone's low-pass state
    ctrl: torch.Tensor  # (nworld, nu): backbone = last applied torque, show = servo targets
    show_targets: torch.Tensor  # (nworld, 10) view into ctrl (written: the servo targets)
    xpos: torch.Tensor  # (nworld, nbody, 3)
    xquat: torch.Tensor  # (nworld, nbody, 4) w, x, y, z
    site_xpos: torch.Tensor  # (nworld, nsite, 3)
    subtree_com: torch.Tensor  # (nworld, nbody, 3)
    cvel: torch.Tensor  # (nworld, nbody, 6): [omega; v] at subtree_com of the root, world axes
    xfrc_applied: torch.Tensor  # (nworld, nbody, 6), written: held until changed
    qfrc_applied: torch.Tensor  # (nworld, nv), written
    time: torch.Tensor  # (nworld,)
    q_target: torch.Tensor  # (nworld, 15) the new policy targets (write with set_targets)
    q_target_prev: torch.Tensor
    filtered_target: torch.Tensor  # (nworld, 15) the low-pass output
    temperature: torch.Tensor  # (nworld, 15) degC, written by the thermal events
    diverged: torch.Tensor  # (nworld,) bool, sticky until reset
    diverged_step: torch.Tensor
    step_count: torch.Tensor  # (1,)


@dataclass
class StepAccumulators:
    """Quantities gathered over the substeps of the last policy step (torch views)."""

    foot_dvz_sq: torch.Tensor  # (nworld, 2) left, right: sum over substeps of dv_z^2 (m^2/s^2)
    foot_dvz_sq_clipped: torch.Tensor  # (nworld, 2): sum of min(dv_z^2, dv_max^2)
    foot_vz: torch.Tensor  # (nworld, 2): sole vertical velocity at the end of the step
    foot_contact: torch.Tensor  # (nworld, 2) bool: foot touched the ground in any substep
    foot_foot_contact: torch.Tensor  # (nworld,) bool: the feet touched each other in any substep
    termination_contact: torch.Tensor  # (nworld,) bool: a termination body touched the ground
    torque: torch.Tensor  # (nworld, 15): applied torque of the last substep
    torque_sq_mean: torch.Tensor  # (nworld, 15): mean over the 12 substeps of tau^2
    temperature_rate: torch.Tensor  # (nworld, 15): (T_end - T_start) / policy dt


def show_actuator_slice(robot) -> slice:
    """The show-function actuators' columns of ctrl; they must be contiguous, so that
    ``show_targets`` can be a view into ctrl rather than a copy."""
    show = robot.actuator_ids("show")
    if len(show) and not np.array_equal(show, np.arange(show[0], show[0] + len(show))):
        raise ValueError("show-function actuators must be contiguous for the show_targets view")
    return slice(int(show[0]), int(show[-1]) + 1) if len(show) else slice(0, 0)


def warp_views(data, pipeline, arrays, show: slice) -> SimViews:
    """Zero-copy views of MuJoCo-Warp's ``data``, the actuator pipeline's state and the health
    flags of ``arrays`` (``olaf.sim.accumulators.AccumulatorArrays``); ``show``: the show
    actuators' columns of ctrl."""
    t, d, p = wp.to_torch, data, pipeline
    ctrl = t(d.ctrl)
    return SimViews(
        qpos=t(d.qpos),
        qvel=t(d.qvel),
        ctrl=ctrl,
        show_targets=ctrl[:, show],
        act=t(d.act),
        xpos=t(d.xpos),
        xquat=t(d.xquat),
        xmat=t(d.xmat),
        xipos=t(d.xipos),
        site_xpos=t(d.site_xpos),
        subtree_com=t(d.subtree_com),
        cvel=t(d.cvel),
        sensordata=t(d.sensordata),
        xfrc_applied=t(d.xfrc_applied),
        qfrc_applied=t(d.qfrc_applied),
        time=t(d.time),
        nacon=t(d.nacon),
        contact_worldid=t(d.contact.worldid),
        contact_geom=t(d.contact.geom),
        contact_dist=t(d.contact.dist),
        contact_pos=t(d.contact.pos),
        contact_frame=t(d.contact.frame),
        q_target=p.targets,
        q_target_prev=p.target_prev,
        filtered_target=p.filtered_target,
        temperature=p.temperature,
        diverged=t(arrays.diverged),
        diverged_step=t(arrays.diverged_step),
        step_count=t(arrays.step_count),
    )


def native_views(
    model, num_worlds: int, show: slice, filter_act: np.ndarray, n_backbone: int, temperature
) -> NativeViews:
    """Zeroed float32 CPU tensors shaped as C MuJoCo's state, which the C backend fills after
    every step and reset. ``filtered_target`` is a view of act's filter columns (``filter_act``:
    the backbone's act addresses, empty without a filter); ``temperature`` the thermal model's
    own array (``n_backbone`` columns, as the targets)."""
    m, n, filt = model, num_worlds, filter_act

    def z(*shape, dtype=torch.float32):
        return torch.zeros(n, *shape, dtype=dtype)

    ctrl = z(m.nu)
    act = z(m.na)
    contiguous = len(filt) and np.array_equal(filt, np.arange(filt[0], filt[0] + len(filt)))
    views = NativeViews(
        qpos=z(m.nq),
        qvel=z(m.nv),
        act=act,
        ctrl=ctrl,
        show_targets=ctrl[:, show],
        xpos=z(m.nbody, 3),
        xquat=z(m.nbody, 4),
        site_xpos=z(m.nsite, 3),
        subtree_com=z(m.nbody, 3),
        cvel=z(m.nbody, 6),
        xfrc_applied=z(m.nbody, 6),
        qfrc_applied=z(m.nv),
        time=z(),
        q_target=z(n_backbone),
        q_target_prev=z(n_backbone),
        filtered_target=act[:, filt[0] : filt[-1] + 1] if contiguous else z(len(filt)),
        temperature=temperature,
        diverged=z(dtype=torch.bool),
        diverged_step=torch.full((n,), -1, dtype=torch.int32),
        step_count=torch.zeros(1, dtype=torch.int32),
    )
    if not contiguous and len(filt):
        raise RuntimeError("the backbone's filter states must be contiguous in act")
    return views


def native_accumulators(num_worlds: int, torque, torque_sq_mean, temperature_rate):
    """Zeroed CPU accumulators for the C backend, with the thermal model's own per-step arrays
    (torque, torque_sq_mean, temperature_rate)."""

    def z(*shape, dtype=torch.float32):
        return torch.zeros(num_worlds, *shape, dtype=dtype)

    return StepAccumulators(
        foot_dvz_sq=z(2),
        foot_dvz_sq_clipped=z(2),
        foot_vz=z(2),
        foot_contact=z(2, dtype=torch.bool),
        foot_foot_contact=z(dtype=torch.bool),
        termination_contact=z(dtype=torch.bool),
        torque=torque,
        torque_sq_mean=torque_sq_mean,
        temperature_rate=temperature_rate,
    )

"""C MuJoCo's state as the C backend keeps it: one float64 full-physics row per world, the form
``mujoco.rollout`` takes and returns, and what the views read from it (kinematics, sole speeds,
health).
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch

STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS
CONTROL = (
    mujoco.mjtState.mjSTATE_CTRL
    | mujoco.mjtState.mjSTATE_QFRC_APPLIED
    | mujoco.mjtState.mjSTATE_XFRC_APPLIED
)


def state_columns(m: mujoco.MjModel) -> tuple[slice, slice, slice]:
    """The qpos, qvel and act columns of a state row: full-physics state = [time, qpos, qvel,
    act, ...]; control = [ctrl, qfrc, xfrc]. Checked against MuJoCo's own ``mj_getState``, since
    the rows are read and written by column here."""
    qpos = slice(1, 1 + m.nq)
    qvel = slice(1 + m.nq, 1 + m.nq + m.nv)
    act = slice(1 + m.nq + m.nv, 1 + m.nq + m.nv + m.na)
    probe = mujoco.MjData(m)
    probe.qpos[:] = np.arange(m.nq) + 1.0
    probe.qvel[:] = -(np.arange(m.nv) + 1.0)
    probe.act[:] = np.arange(m.na) + 0.5
    s = np.empty(mujoco.mj_stateSize(m, STATE))
    mujoco.mj_getState(m, probe, s, STATE)
    ok = (
        np.array_equal(s[qpos], probe.qpos)
        and np.array_equal(s[qvel], probe.qvel)
        and np.array_equal(s[act], probe.act)
    )
    if not ok:
        raise RuntimeError("MuJoCo's full-physics state layout is not [time, qpos, qvel, act]")
    return qpos, qvel, act


def write_kinematics(models, d: mujoco.MjData, qpos, qvel, worlds: np.ndarray, views) -> None:
    """Kinematics of these worlds' ``qpos``/``qvel`` rows (positions, frames, subtree CoMs, body
    velocities) into ``views``, world by world through one scratch MjData ``d``."""
    v = views
    xpos, xquat, site = v.xpos.numpy(), v.xquat.numpy(), v.site_xpos.numpy()
    com, cvel = v.subtree_com.numpy(), v.cvel.numpy()
    # MjData's arrays are views of its buffers: taken once, not per world
    dq, dv, dx, dxq, ds, dc, dcv = (
        d.qpos,
        d.qvel,
        d.xpos,
        d.xquat,
        d.site_xpos,
        d.subtree_com,
        d.cvel,
    )
    kinematics, com_pos, com_vel = mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_comVel
    for w in worlds:
        m = models[w]
        dq[:] = qpos[w]
        dv[:] = qvel[w]
        kinematics(m, d)
        com_pos(m, d)
        com_vel(m, d)
        xpos[w] = dx
        xquat[w] = dxq
        site[w] = ds
        com[w] = dc
        cvel[w] = dcv


def sole_vz(views, idx: torch.Tensor, foot_body, foot_site, foot_root) -> torch.Tensor:
    """(len(idx), 2) the soles' vertical speeds from their bodies' cvel, as the Warp backend's
    foot_velocity."""
    v = views
    c = v.cvel[idx][:, foot_body]
    p = v.site_xpos[idx][:, foot_site] - v.subtree_com[idx][:, foot_root]
    return (c[..., 3:] + torch.cross(c[..., :3], p, dim=-1))[..., 2]


def unhealthy(
    state: np.ndarray, qvel: slice, qvel_limit: float, t_expected: np.ndarray, physics_dt: float
) -> np.ndarray:
    """(nworld,) bool: the state is not finite, too fast, or was reset by MuJoCo itself (its
    bad-state guard restarts a world at time 0, so its time is not the one expected)."""
    bad = ~np.isfinite(state).all(axis=1)
    bad |= np.abs(state[:, qvel]).max(axis=1) > qvel_limit
    bad |= np.abs(state[:, 0] - t_expected) > 0.5 * physics_dt
    return bad

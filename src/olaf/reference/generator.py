"""Online: the generator x_t = f(p_PF, g_t[, phi_t]) (paper eq. motion_generation), batched torch.

Multilinear interpolation over the cached grid of control inputs (and, walking, linear over the
gait phase, which wraps), then path-frame alignment. Works on any device; no loop over worlds
(the only Python loop is over the 2^k corners of a grid cell).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import torch

from olaf.reference import path_frame as pf
from olaf.reference.library import STAND_FIELDS, WALK_FIELDS, ReferenceLibrary
from olaf.rotations import quat_conj, quat_mul, quat_normalize

NECK = slice(0, 3)  # g_t starts with the neck targets (pitch, yaw, roll) for both policies


def _in_world(to_world, name: str) -> property:
    """A path-frame field of the reference expressed in the world, computed when read."""
    return property(lambda self: to_world(self.frame, getattr(self, name)))


@dataclass
class Reference:
    """The kinematic target x_t for N worlds: path-frame quantities (superscript P in the paper)
    and the path frame they are relative to. Velocities are world-frame velocities expressed in
    the path frame's axes. Joints: the 15 backbone joints in actuator order (left leg, right leg,
    neck).

    The world-frame versions (suffix ``_w``) are properties, computed when asked for: the rewards
    and observations of the training step use only the path-frame quantities, so the step does
    not pay for the world ones (six frame transforms, about 60 kernel launches on each call of
    the generator); evaluation, the runtime and the tests ask for them."""

    torso_pos: torch.Tensor  # (N, 3)
    torso_quat: torch.Tensor  # (N, 4) w, x, y, z, relative to the path frame
    torso_lin_vel: torch.Tensor  # (N, 3)
    torso_ang_vel: torch.Tensor  # (N, 3)
    joint_pos: torch.Tensor  # (N, 15)
    joint_vel: torch.Tensor  # (N, 15)
    contact: torch.Tensor  # (N, 2) c_L, c_R in {0, 1}
    foot_pos: torch.Tensor  # (N, 2, 3) foot sole sites (left, right)
    com: torch.Tensor  # (N, 3) whole-body centre of mass (neck at its default)
    frame: torch.Tensor  # (N, 3) the path frame (x, y, yaw) the reference is relative to

    torso_pos_w = _in_world(pf.pos_to_world, "torso_pos")
    torso_quat_w = _in_world(pf.quat_to_world, "torso_quat")
    torso_lin_vel_w = _in_world(pf.vec_to_world, "torso_lin_vel")
    torso_ang_vel_w = _in_world(pf.vec_to_world, "torso_ang_vel")
    foot_pos_w = _in_world(pf.pos_to_world, "foot_pos")
    com_w = _in_world(pf.pos_to_world, "com")

    def as_dict(self) -> dict[str, torch.Tensor]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


class GridInterpolator:
    """Multilinear interpolation of a table (n_1, ..., n_k[, n_phase], D) on a rectilinear grid;
    an optional last axis is a periodic phase in [0, 1) sampled at i / n_phase. Inputs outside
    the grid are clamped to it. Quaternion columns are blended with sign alignment to the first
    corner and renormalised (normalised lerp)."""

    def __init__(self, axes, table: torch.Tensor, periodic: bool, quat_cols: slice | None = None):
        self.axes = [torch.as_tensor(a, dtype=table.dtype, device=table.device) for a in axes]
        self.periodic = periodic
        self.shape = tuple(table.shape[:-1])
        self.dim = table.shape[-1]
        self.table = table.reshape(-1, self.dim).contiguous()
        strides, s = [], 1
        for n in reversed(self.shape):
            strides.append(s)
            s *= n
        self.strides = list(reversed(strides))
        self.quat_cols = quat_cols

    def _cell(self, x: torch.Tensor, axis: int, rate: torch.Tensor | None = None):
        """Cell indices, the weight w of the upper corner, and dw/dt for coordinates moving at
        ``rate`` (zero where the grid clamps them: the clamped value does not move)."""
        g = self.axes[axis]
        inside = (x >= g[0]) & (x <= g[-1])
        x = x.clamp(g[0], g[-1])
        i = (torch.searchsorted(g, x.contiguous(), right=True) - 1).clamp(0, len(g) - 2)
        width = g[i + 1] - g[i]
        w = (x - g[i]) / width
        w_rate = None if rate is None else torch.where(inside, rate / width, 0.0)
        return i, i + 1, w, w_rate

    def __call__(
        self,
        coords: torch.Tensor,
        phase: torch.Tensor | None = None,
        rate: torch.Tensor | None = None,
    ):
        """The interpolated rows (N, D); with ``rate`` (N, k), dcoords/dt, also their time
        derivative (N, D) along that motion, exact within a cell (the product rule on the
        corner weights; the phase, if any, held still)."""
        axes = range(len(self.axes))
        cells = [self._cell(coords[:, a], a, None if rate is None else rate[:, a]) for a in axes]
        if self.periodic:
            assert phase is not None  # a periodic table is also indexed by the phase
            n = self.shape[-1]
            s = torch.remainder(phase, 1.0) * n
            i0 = torch.floor(s).long()
            w = s - i0
            i0 = torch.remainder(i0, n)
            cells.append((i0, torch.remainder(i0 + 1, n), w, None if rate is None else 0.0 * w))
        # all 2^k corners at once: index and weight (C, N), one gather (C, N, D), one reduction
        index = torch.zeros((), dtype=torch.long, device=self.table.device)
        weight = torch.ones((), dtype=self.table.dtype, device=self.table.device)
        weight_rate = torch.zeros((), dtype=self.table.dtype, device=self.table.device)
        for a, (lo, hi, w, w_rate) in enumerate(cells):
            if a:
                index, weight = index[..., None, :], weight[..., None, :]
                if rate is not None:
                    weight_rate = weight_rate[..., None, :]
            index = (index + torch.stack((lo, hi)) * self.strides[a]).reshape(-1, lo.shape[0])
            corners = torch.stack((1 - w, w))
            if rate is not None:
                weight_rate = weight_rate * corners + weight * torch.stack((-w_rate, w_rate))
                weight_rate = weight_rate.reshape(-1, lo.shape[0])
            weight = (weight * corners).reshape(-1, lo.shape[0])
        v = self.table[index]
        out = torch.einsum("cn,cnd->nd", weight, v)
        out_rate = None if rate is None else torch.einsum("cn,cnd->nd", weight_rate, v)
        if self.quat_cols is not None:  # blend the quaternions in one hemisphere
            q = v[..., self.quat_cols]
            sign = torch.where((q * q[:1]).sum(-1) < 0, -1.0, 1.0)
            out[:, self.quat_cols] = torch.einsum("cn,cnd->nd", weight * sign, q)
            if out_rate is not None:
                out_rate[:, self.quat_cols] = torch.einsum("cn,cnd->nd", weight_rate * sign, q)
        return out if rate is None else (out, out_rate)


def _columns(spec: dict[str, int]) -> dict[str, slice]:
    cols, start = {}, 0
    for k, d in spec.items():
        cols[k] = slice(start, start + d)
        start += d
    return cols


def angular_velocity(q: torch.Tensor, q_rate: torch.Tensor) -> torch.Tensor:
    """omega (N, 3), in the frame q maps into, of the normalised quaternion q / |q| whose
    unnormalised form moves at ``q_rate``: omega = 2 vec(dq_hat/dt conj(q_hat))."""
    norm = q.norm(dim=-1, keepdim=True)
    q_hat = q / norm
    q_hat_rate = (q_rate - q_hat * (q_hat * q_rate).sum(-1, keepdim=True)) / norm
    return 2.0 * quat_mul(q_hat_rate, quat_conj(q_hat))[:, 1:]


class _Generator:
    kind: str
    command_names: tuple[str, ...]
    axes: tuple[np.ndarray, ...]  # the library's command grids

    def __init__(self, lib: ReferenceLibrary, robot, device="cpu", dtype=torch.float32):
        self.library = lib
        self.device = torch.device(device)
        self.dtype = dtype
        rng = robot.joint_range("neck")
        self.neck_low = torch.tensor(rng[:, 0], dtype=dtype, device=self.device)
        self.neck_high = torch.tensor(rng[:, 1], dtype=dtype, device=self.device)

    def _table(self, data: dict, spec: dict[str, int]) -> torch.Tensor:
        return torch.cat([torch.as_tensor(data[k], dtype=self.dtype) for k in spec], -1).to(
            self.device
        )

    @property
    def command_ranges(self) -> dict[str, tuple[float, float]]:
        """Documented range of each entry of g_t (the grid's extent; neck: its joint limits)."""
        out = {}
        for i, n in enumerate(("neck_pitch", "neck_yaw", "neck_roll")):
            out[n] = (float(self.neck_low[i]), float(self.neck_high[i]))
        for n, g in zip(self.command_names[3:], self.axes, strict=True):
            out[n] = (float(g[0]), float(g[-1]))
        return out

    def _assemble(
        self,
        frame,
        v: torch.Tensor,
        cols,
        g: torch.Tensor,
        moving: bool,
        g_rate=None,
        v_rate: torch.Tensor | None = None,
    ) -> Reference:
        """The reference from interpolated library columns ``v``. Velocities: the library's own
        (``moving``: the walk cycle's), else the rate of the poses ``v_rate`` = dv/dt as g_t
        moves (standing), else zero (g_t holds still)."""
        n = v.shape[0]
        frame = frame.to(self.dtype, copy=True)  # its own copy: resets write the env's in place
        g_neck = g[:, NECK].to(self.dtype)
        neck = g_neck.clamp(self.neck_low, self.neck_high)
        # the neck reference is g_t's neck targets, so its velocity is their rate (0 where
        # clamped at a joint limit, or when g_t holds still: no rate given)
        if g_rate is None:
            neck_vel = torch.zeros_like(neck)
        else:
            neck_vel = torch.where(neck == g_neck, g_rate[:, NECK].to(self.dtype), 0.0)
        quat = quat_normalize(v[:, cols["torso_quat"]])
        torso_pos = v[:, cols["torso_pos"]]
        foot = v[:, cols["foot_pos"]].reshape(n, 2, 3)
        if moving:
            lin, ang = v[:, cols["torso_lin_vel"]], v[:, cols["torso_ang_vel"]]
            leg_vel = v[:, cols["leg_vel"]]
        elif v_rate is not None:
            lin = v_rate[:, cols["torso_pos"]]
            ang = angular_velocity(v[:, cols["torso_quat"]], v_rate[:, cols["torso_quat"]])
            leg_vel = v_rate[:, cols["leg_pos"]]
        else:
            lin = ang = torch.zeros(n, 3, dtype=self.dtype, device=self.device)
            leg_vel = torch.zeros(n, 12, dtype=self.dtype, device=self.device)
        return Reference(
            torso_pos=torso_pos,
            torso_quat=quat,
            torso_lin_vel=lin,
            torso_ang_vel=ang,
            joint_pos=torch.cat((v[:, cols["leg_pos"]], neck), 1),
            joint_vel=torch.cat((leg_vel, neck_vel), 1),
            contact=(v[:, cols["contact"]] > 0.5).to(self.dtype),
            foot_pos=foot,
            com=v[:, cols["com"]],
            frame=frame,
        )


class WalkGenerator(_Generator):
    """f(p_PF, g, phi) for walking; g = (neck pitch, yaw, roll, vx, vy, yaw rate)."""

    kind = "walk"
    command_names = ("neck_pitch", "neck_yaw", "neck_roll", "vx", "vy", "yaw_rate")

    def __init__(self, lib: ReferenceLibrary, robot, device="cpu", dtype=torch.float32):
        super().__init__(lib, robot, device, dtype)
        self.cols = _columns(WALK_FIELDS)
        self.axes = lib.walk_axes
        table = self._table(lib.walk, WALK_FIELDS)
        self.interp = GridInterpolator(
            self.axes, table, periodic=True, quat_cols=self.cols["torso_quat"]
        )
        self.period = lib.period  # s per gait cycle: phi advances by dt / period

    def __call__(
        self, path_frame: torch.Tensor, g: torch.Tensor, phase: torch.Tensor, g_rate=None
    ) -> Reference:
        """``g_rate``: dg/dt (N, 6), for the neck reference's velocity; None: g holds still."""
        v = self.interp(g[:, 3:6].to(self.dtype), phase.to(self.dtype))
        return self._assemble(path_frame, v, self.cols, g, moving=True, g_rate=g_rate)


class StandGenerator(_Generator):
    """f(p_PF, g) for standing; g = (neck pitch, yaw, roll, torso roll, pitch, yaw, height)."""

    kind = "stand"
    command_names: tuple[str, ...] = ("neck_pitch", "neck_yaw", "neck_roll")
    command_names += ("torso_roll", "torso_pitch", "torso_yaw", "torso_height")

    def __init__(self, lib: ReferenceLibrary, robot, device="cpu", dtype=torch.float32):
        super().__init__(lib, robot, device, dtype)
        self.cols = _columns(STAND_FIELDS)
        self.axes = lib.stand_axes
        table = self._table(lib.stand, STAND_FIELDS)
        self.interp = GridInterpolator(
            self.axes, table, periodic=False, quat_cols=self.cols["torso_quat"]
        )
        self.period = lib.period  # unused by standing; kept so both generators look alike

    def __call__(
        self,
        path_frame: torch.Tensor,
        g: torch.Tensor,
        phase: torch.Tensor | None = None,
        g_rate=None,
    ) -> Reference:
        """``g_rate``: dg/dt (N, 7), for the reference's velocities; None: g holds still.

        The torso and leg velocities are the time derivative of the interpolated poses along
        g_t's motion, d/dt v(g(t)) = dv/dg . dg/dt, exact within a grid cell (the
        interpolation's own derivative; zero where the grid clamps)."""
        x = g[:, 3:7].to(self.dtype)
        if g_rate is None:
            v, v_rate = self.interp(x), None
        else:
            v, v_rate = self.interp(x, rate=g_rate[:, 3:7].to(self.dtype))
        return self._assemble(
            path_frame, v, self.cols, g, moving=False, g_rate=g_rate, v_rate=v_rate
        )

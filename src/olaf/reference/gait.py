"""The stylized heel-toe walk cycle, as world-frame foot, CoM and torso trajectories of time.

One ``WalkCycle`` is one commanded path velocity (vx, vy, yaw rate). The path frame starts at the
world origin at t = 0 and moves with the constant twist; everything here is a function of t that
works for any real t, and the cycle is periodic relative to the moving path frame.

Timing (phase phi = t / period): a cycle is two steps of Ts = period / 2. The left heel strikes at
phi = 0, the right at phi = 0.5. Each step starts with double support (T_ds = double_support Ts):
the landing foot rolls from its heel to flat during the first `front_roll` of it while the ZMP
moves over to it, and the rear foot rolls onto its toe during the last `rear_roll`, then lifts off.

Heel-toe roll: the foot pivots on its heel (toe-up) or toe (heel-up) contact spheres, which roll
without slipping, so the contact points never slide. Angles scale with forward speed and change
sign walking backward (toe strike, heel-off last); stepping in place is flat-footed. Swing: a
quintic from the lift-off state (position, velocity, acceleration, pitch) to the touchdown state,
plus a lift bump and a small outward bulge.

Torso: the CoM follows the periodic LIPM solution for the ZMP reference (heel-to-toe travel on the
stance foot, smooth transfer in double support), with a height bob; the torso rolls toward the
stance foot with the lateral sway (Olaf's waddle) and leans with speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from olaf.reference import lipm
from olaf.reference.params import WalkParams

LEFT, RIGHT = 0, 1
SIDE_SIGN = np.array([1.0, -1.0])  # lateral direction of each foot (left is +y)


@dataclass(frozen=True)
class FootGeometry:
    """Contact spheres of a foot in its sole site frame (x forward, z up, site at the sole)."""

    spheres: np.ndarray  # (n, 3) sphere centres
    radius: float
    heel_x: float  # x of the rearmost spheres (the heel pivot)
    toe_x: float  # x of the frontmost spheres (the toe pivot)
    center_z: float  # z of the pivot sphere centres above the site
    stance_width: float  # m between the two foot sites in the `stand` keyframe
    site_height: float  # m of the foot sites above the ground in `stand`


def smooth_transfer(u: np.ndarray, k: float) -> np.ndarray:
    """0 -> 1 on u in [0, 1], u^k / (u^k + (1-u)^k): k = 1 linear, larger k steeper mid-way."""
    u = np.clip(u, 0.0, 1.0)
    a, b = u**k, (1 - u) ** k
    return a / (a + b)


def quintic(p0, v0, a0, p1, v1, a1, u, duration):
    """Quintic Hermite on u in [0, 1] over `duration` (value, and d/dt, d2/dt2); vectors (n, d)."""
    u = u[:, None]
    D = duration
    h = [
        1 - 10 * u**3 + 15 * u**4 - 6 * u**5,
        u - 6 * u**3 + 8 * u**4 - 3 * u**5,
        0.5 * u**2 - 1.5 * u**3 + 1.5 * u**4 - 0.5 * u**5,
        10 * u**3 - 15 * u**4 + 6 * u**5,
        -4 * u**3 + 7 * u**4 - 3 * u**5,
        0.5 * u**3 - u**4 + 0.5 * u**5,
    ]
    return (
        h[0] * p0
        + h[1] * (D * v0)
        + h[2] * (D**2 * a0)
        + h[3] * p1
        + h[4] * (D * v1)
        + h[5] * (D**2 * a1)
    )


def smoothstep5(u: np.ndarray):
    """10u^3 - 15u^4 + 6u^5 on [0, 1] and its first two derivatives (zero at both ends)."""
    u = np.clip(u, 0.0, 1.0)
    return (
        10 * u**3 - 15 * u**4 + 6 * u**5,
        30 * u**2 - 60 * u**3 + 30 * u**4,
        60 * u - 180 * u**2 + 120 * u**3,
    )


def ease_in(u: np.ndarray):
    """2u^3 - u^4 on [0, 1] and its derivatives: starts at rest (value, slope, curvature 0),
    ends at 1 with slope 2 and zero curvature."""
    u = np.clip(u, 0.0, 1.0)
    return 2 * u**3 - u**4, 6 * u**2 - 4 * u**3, 12 * u - 12 * u**2


def bump(u: np.ndarray) -> np.ndarray:
    """64 u^3 (1-u)^3: 0 with zero slope and curvature at both ends, 1 at u = 0.5."""
    u = np.clip(u, 0.0, 1.0)
    return 64.0 * u**3 * (1 - u) ** 3


def rot_z(yaw: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    z, o = np.zeros_like(yaw), np.ones_like(yaw)
    return np.stack(
        [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2
    )


def rot_y(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack(
        [np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2
    )


def rot_x(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack(
        [np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2
    )


class WalkCycle:
    """Foot, ZMP, CoM and torso trajectories of the walk for one command (vx, vy, yaw_rate)."""

    def __init__(self, params: WalkParams, foot: FootGeometry, command, n_lipm: int = 1024):
        self.p = params
        self.foot = foot
        self.vx, self.vy, self.wz = (float(c) for c in command)
        self.v = complex(self.vx, self.vy)
        self.T = params.period
        self.Ts = 0.5 * self.T
        self.T_ds = params.double_support * self.Ts
        self.T_stance = self.Ts + self.T_ds
        self.T_swing = self.T - self.T_stance
        self.width = params.stance_width if params.stance_width is not None else foot.stance_width
        # heel-toe angles: signed pitch about the foot's y axis (positive: toe down)
        s = np.clip(self.vx / params.heel_toe_full_speed, -1.0, 1.0) if params.heel_toe else 0.0
        self.pitch_strike = -s * params.heel_strike_angle
        self.pitch_off = s * params.toe_off_angle
        self.zmp_travel = s * params.zmp_travel if params.heel_toe else 0.0
        self.zmp_correction: lipm.FourierSeries | None = None
        self.n_lipm = n_lipm
        self._solve_com(n_lipm)

    def correct_zmp(self, offset: np.ndarray) -> None:
        """Re-plan the CoM for a ZMP offset (complex, path frame, uniform samples over a cycle):
        what the full multibody dynamics (swinging legs, rolling torso) add to the cart-table
        ZMP. The pendulum then aims at reference - offset, so the whole body lands on the
        reference (a dynamics filter, as in Kajita's ZMP-based pattern generators)."""
        self.zmp_correction = lipm.FourierSeries(np.asarray(offset, dtype=complex), self.T)
        self._solve_com(self.n_lipm)

    # --- path frame ------------------------------------------------------------------------------

    def path_pose(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Ideal path frame at t: position (n, 2) and yaw (n,); identity at t = 0."""
        t = np.asarray(t, dtype=float)
        half = 0.5 * self.wz * t
        sinc = np.sinc(half / np.pi)
        z = self.v * t * sinc * np.exp(1j * half)
        return np.stack([z.real, z.imag], -1), self.wz * t

    def to_path(self, t, xy_world: np.ndarray) -> np.ndarray:
        """World points (n, 2) at times t expressed in the path frame of that time."""
        pos, yaw = self.path_pose(t)
        z = ((xy_world[:, 0] - pos[:, 0]) + 1j * (xy_world[:, 1] - pos[:, 1])) * np.exp(-1j * yaw)
        return np.stack([z.real, z.imag], -1)

    # --- footsteps and feet ----------------------------------------------------------------------

    def footprint(self, side, j) -> tuple[np.ndarray, np.ndarray]:
        """Flat pose of foot `side`'s stance number j: site position (n, 3) on the ground, yaw (n,).

        Placed beside the path frame as it is at the middle of that stance, so the cycle is
        symmetric about the path for every command."""
        side = np.asarray(side)
        t_mid = side * self.Ts + np.asarray(j) * self.T + 0.5 * self.T_stance
        pos, yaw = self.path_pose(t_mid)
        lat = SIDE_SIGN[side] * 0.5 * self.width
        xy = pos + lat[:, None] * np.stack([-np.sin(yaw), np.cos(yaw)], -1)
        return np.concatenate([xy, np.zeros((xy.shape[0], 1))], -1), yaw

    def stance_pitch(self, tau: np.ndarray):
        """Foot pitch and its first two time derivatives at stance time tau in [0, T_stance].

        The landing foot arrives rolling (toe up, pitch rate 2 |strike| / roll time) and eases to
        flat; the rear foot eases into its toe roll and leaves the ground still rolling, so the
        swing carries the heel-up motion on (profile 2u^3 - u^4: zero rate and curvature where
        it meets flat stance, zero curvature where it meets the swing: twice differentiable)."""
        r1 = self.p.front_roll * self.T_ds
        r2 = self.p.rear_roll * self.T_ds
        th, dth, ddth = (np.zeros_like(tau) for _ in range(3))
        a = tau < r1
        if r1 > 0 and a.any():
            g, dg, ddg = ease_in(1 - tau[a] / r1)
            th[a] = self.pitch_strike * g
            dth[a] = -self.pitch_strike * dg / r1
            ddth[a] = self.pitch_strike * ddg / r1**2
        b = tau > self.T_stance - r2
        if r2 > 0 and b.any():
            g, dg, ddg = ease_in((tau[b] - (self.T_stance - r2)) / r2)
            th[b] = self.pitch_off * g
            dth[b] = self.pitch_off * dg / r2
            ddth[b] = self.pitch_off * ddg / r2**2
        return th, dth, ddth

    def rolled_site(self, th: np.ndarray):
        """Site offset from the footprint (foot heading frame, (n, 3)) when the foot is pitched by
        th on its heel (th < 0) or toe (th > 0) spheres rolling without slip; and d/dth, d2/dth2."""
        f = self.foot
        xc = np.where(th < 0, f.heel_x, f.toe_x)
        zc, r = f.center_z, f.radius
        c, s = np.cos(th), np.sin(th)
        z = np.zeros_like(th)
        pos = np.stack([xc + r * th - (c * xc + s * zc), z, zc + s * xc - c * zc], -1)
        d1 = np.stack([r + s * xc - c * zc, z, c * xc + s * zc], -1)
        d2 = np.stack([c * xc + s * zc, z, -s * xc + c * zc], -1)
        return pos, d1, d2

    def _stance_state(self, side, j, tau):
        """Site position, velocity, acceleration (world), yaw, pitch (+ rate, acc) in stance."""
        fp, yaw = self.footprint(side, j)
        th, dth, ddth = self.stance_pitch(tau)
        off, d1, d2 = self.rolled_site(th)
        R = rot_z(yaw)
        pos = fp + np.einsum("nij,nj->ni", R, off)
        vel = np.einsum("nij,nj->ni", R, d1 * dth[:, None])
        acc = np.einsum("nij,nj->ni", R, d2 * dth[:, None] ** 2 + d1 * ddth[:, None])
        return pos, vel, acc, yaw, th, dth, ddth

    def foot_state(self, side: int, t) -> dict[str, np.ndarray]:
        """Foot site pose of one side at times t: pos (n, 3), yaw, pitch, contact (stance) flag."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = t.shape[0]
        rel = t - side * self.Ts
        j = np.floor(rel / self.T).astype(int)
        tau = rel - j * self.T
        stance = tau < self.T_stance
        sides = np.full(n, side)
        pos, yaw, pitch = np.zeros((n, 3)), np.zeros(n), np.zeros(n)
        s = stance
        if s.any():
            p, _, _, y, th, _, _ = self._stance_state(sides[s], j[s], tau[s])
            pos[s], yaw[s], pitch[s] = p, y, th
        w = ~stance
        if w.any():
            tend = np.full(w.sum(), self.T_stance)
            p0, v0, a0, y0, th0, dth0, ddth0 = self._stance_state(sides[w], j[w], tend)
            p1, v1, a1, y1, th1, dth1, ddth1 = self._stance_state(
                sides[w], j[w] + 1, np.zeros(w.sum())
            )
            u = (tau[w] - self.T_stance) / self.T_swing
            D = self.T_swing
            p = quintic(p0, v0, a0, p1, v1, a1, u, D)
            b = bump(u)
            ymid = 0.5 * (y0 + y1)
            outward = SIDE_SIGN[side] * np.stack([-np.sin(ymid), np.cos(ymid)], -1)
            p[:, :2] += self.p.swing_outward * b[:, None] * outward
            p[:, 2] += self.p.step_height * b
            z1 = np.zeros((w.sum(), 1))
            yw = quintic(y0[:, None], z1, z1, y1[:, None], z1, z1, u, D)[:, 0]
            th = quintic(
                th0[:, None],
                dth0[:, None],
                ddth0[:, None],
                th1[:, None],
                dth1[:, None],
                ddth1[:, None],
                u,
                D,
            )[:, 0]
            pos[w], yaw[w], pitch[w] = p, yw, th
        return {"pos": pos, "yaw": yaw, "pitch": pitch, "contact": stance}

    def foot_rotation(self, yaw, pitch) -> np.ndarray:
        return rot_z(yaw) @ rot_y(pitch)

    def sphere_centres(self, side: int, t) -> np.ndarray:
        """World positions (n, k, 3) of a foot's contact spheres."""
        st = self.foot_state(side, t)
        R = self.foot_rotation(st["yaw"], st["pitch"])
        return st["pos"][:, None, :] + np.einsum("nij,kj->nki", R, self.foot.spheres)

    # --- balance: ZMP reference, CoM, torso ------------------------------------------------------

    def zmp_reference(self, t) -> np.ndarray:
        """World ZMP reference (n, 2): heel-to-toe travel along the stance foot in single support,
        a smooth transfer from the rear to the landing foot in double support."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        k = np.floor(t / self.Ts).astype(int)  # step k: foot k % 2 landed at k Ts
        u = t - k * self.Ts
        front, jf = k % 2, k // 2
        rear, jr = (k - 1) % 2, (k - 1) // 2
        half = 0.5 * self.zmp_travel

        def on_foot(side, j, x_local):
            fp, yaw = self.footprint(side, j)
            return fp[:, :2] + x_local[:, None] * np.stack([np.cos(yaw), np.sin(yaw)], -1)

        n = t.shape[0]
        ds = u < self.T_ds
        ss_u = np.clip((u - self.T_ds) / (self.Ts - self.T_ds), 0.0, 1.0)
        p_ss = on_foot(front, jf, -half + 2 * half * ss_u)
        p_from = on_foot(rear, jr, np.full(n, half))
        p_to = on_foot(front, jf, np.full(n, -half))
        lam = smooth_transfer(u / self.T_ds, self.p.zmp_sharpness)[:, None]
        return np.where(ds[:, None], (1 - lam) * p_from + lam * p_to, p_ss)

    def com_height(self, t, derivative: int = 0) -> np.ndarray:
        """CoM height: mean plus a bob at step frequency, highest at mid single support."""
        t = np.asarray(t, dtype=float)
        w = 2 * np.pi / self.Ts
        t_peak = 0.5 * (self.T_ds + self.Ts)
        ph = w * (t - t_peak)
        b = self.p.bob
        if derivative == 0:
            return self.p.com_height + b * np.cos(ph)
        if derivative == 1:
            return -b * w * np.sin(ph)
        return -b * w**2 * np.cos(ph)

    def _solve_com(self, M: int) -> None:
        t = np.arange(M) * self.T / M
        zmp = self.to_path(t, self.zmp_reference(t))
        zmp_c = zmp[:, 0] + 1j * zmp[:, 1]
        h = self.com_height(t) / (lipm.GRAVITY + self.com_height(t, 2))
        target = zmp_c if self.zmp_correction is None else zmp_c - self.zmp_correction(t)
        c = lipm.periodic_com(target, h, self.T, self.wz, self.v)
        self.com_series = lipm.FourierSeries(c, self.T)
        self.zmp_ref_p = zmp_c
        self.lipm_t = t
        self.sway_mean = float(np.mean(c.imag))
        self.sway_amp = float(np.max(np.abs(c.imag - self.sway_mean)))

    def com_path(self, t) -> np.ndarray:
        """CoM in the path frame, (n, 3)."""
        c = self.com_series(np.atleast_1d(t))
        return np.stack([c.real, c.imag, self.com_height(np.atleast_1d(t))], -1)

    def com_world(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        pos, yaw = self.path_pose(t)
        c = self.com_series(t) * np.exp(1j * yaw) + (pos[:, 0] + 1j * pos[:, 1])
        return np.stack([c.real, c.imag, self.com_height(t)], -1)

    def torso_rpy_path(self, t) -> np.ndarray:
        """Torso roll, pitch, yaw relative to the path frame (n, 3)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        sway = (self.com_series(t).imag - self.sway_mean) / max(self.sway_amp, 1e-9)
        roll = -self.p.waddle_roll * sway  # top of the body toward the stance foot
        pitch = np.full_like(t, self.p.lean_per_speed * self.vx)
        return np.stack([roll, pitch, np.zeros_like(t)], -1)

    def torso_rotation(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        rpy = self.torso_rpy_path(t)
        _, yaw = self.path_pose(t)
        return rot_z(yaw + rpy[:, 2]) @ rot_y(rpy[:, 1]) @ rot_x(rpy[:, 0])

    def zmp_world(self, t, dt: float = 1e-3) -> np.ndarray:
        """Cart-table ZMP of the CoM trajectory (world, (n, 2)), from its accelerations."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        c = self.com_world(t)
        a = (self.com_world(t + dt) - 2 * c + self.com_world(t - dt)) / dt**2
        return c[:, :2] - (c[:, 2] / (lipm.GRAVITY + a[:, 2]))[:, None] * a[:, :2]

    # --- targets for the IK ----------------------------------------------------------------------

    def targets(self, t, dt: float = 1e-5) -> dict[str, np.ndarray]:
        """Everything the whole-body IK tracks at times t, with time derivatives (world frame)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))

        def poses(tt):
            feet = [self.foot_state(s, tt) for s in (LEFT, RIGHT)]
            pos = np.stack([f["pos"] for f in feet], 1)
            rot = np.stack([self.foot_rotation(f["yaw"], f["pitch"]) for f in feet], 1)
            return pos, rot, self.com_world(tt), self.torso_rotation(tt)

        fp, fr, com, tr = poses(t)
        fp_p, fr_p, com_p, tr_p = poses(t + dt)
        fp_m, fr_m, com_m, tr_m = poses(t - dt)
        contact = np.stack([self.foot_state(s, t)["contact"] for s in (LEFT, RIGHT)], 1)
        return {
            "foot_pos": fp,
            "foot_rot": fr,
            "foot_vel": (fp_p - fp_m) / (2 * dt),
            "foot_ang_vel": angular_velocity(fr_m, fr_p, 2 * dt),
            "com": com,
            "com_vel": (com_p - com_m) / (2 * dt),
            "torso_rot": tr,
            "torso_ang_vel": angular_velocity(tr_m, tr_p, 2 * dt),
            "contact": contact,
        }


def rotvec_of(R: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) of rotation matrices (..., 3, 3) (angles below pi)."""
    cos = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1) / 2, -1.0, 1.0)
    angle = np.arccos(cos)
    v = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1
    )
    s = np.sin(angle)
    scale = np.where(s > 1e-9, angle / (2 * np.where(s > 1e-9, s, 1.0)), 0.5)
    return v * scale[..., None]


def angular_velocity(R0: np.ndarray, R1: np.ndarray, dt: float) -> np.ndarray:
    """World-frame angular velocity taking R0 to R1 in dt."""
    return rotvec_of(R1 @ np.swapaxes(R0, -1, -2)) / dt


def foot_geometry(robot) -> FootGeometry:
    """Read the heel/toe contact spheres of the feet from the model (both feet must agree)."""
    import mujoco

    m = robot.model
    d = mujoco.MjData(m)
    d.qpos[:] = robot.keyframe_qpos("stand")
    mujoco.mj_kinematics(m, d)
    per_side = []
    for side, sid in zip(("left", "right"), robot.foot_site_ids, strict=True):
        R = d.site_xmat[sid].reshape(3, 3)
        torso_yaw = 0.0
        if np.abs(R - rot_z(np.array(torso_yaw))).max() > 1e-6:
            raise ValueError(f"{side} foot site must face forward, level, in the stand keyframe")
        gids = robot.foot_geom_ids(side)
        if any(m.geom_type[g] != mujoco.mjtGeom.mjGEOM_SPHERE for g in gids):
            raise ValueError("foot contact geoms must be spheres")
        centres = np.array([R.T @ (d.geom_xpos[g] - d.site_xpos[sid]) for g in gids])
        radii = m.geom_size[gids, 0]
        per_side.append((centres[np.lexsort((centres[:, 1], centres[:, 0]))], radii))
    (cl, rl), (cr, rr) = per_side
    if np.abs(cl - cr).max() > 1e-6 or np.ptp(np.concatenate([rl, rr])) > 1e-9:
        raise ValueError("left and right feet must have the same contact spheres")
    r = float(rl[0])
    heel_x, toe_x = float(cl[:, 0].min()), float(cl[:, 0].max())
    zc = float(cl[:, 2].mean())
    if np.ptp(cl[:, 2]) > 1e-9 or abs(zc - r) > 1e-6:
        raise ValueError("foot spheres must be level and tangent to the sole site plane")
    sp = d.site_xpos[robot.foot_site_ids]
    return FootGeometry(
        spheres=cl,
        radius=r,
        heel_x=heel_x,
        toe_x=toe_x,
        center_z=zc,
        stance_width=float(np.linalg.norm(sp[0, :2] - sp[1, :2])),
        site_height=float(sp[:, 2].mean()),
    )

"""The show functions' linkages (paper, "Show Functions"): loop closure, forward kinematics and
the actuator angle of a pose, for a planar 4-bar and a spherical 5-bar, and Olaf's dimensions.

Olaf's MJCF models the show functions in FUNCTIONAL coordinates, the space in which animation is
authored and composited (arm swing, arm pitch, jaw, eyebrow, eye yaw, eye pitch, eyelid). The real
robot drives several of them through linkages, so a servo angle is not the functional angle:

- arm: a spherical 5-bar (all five joint axes through the shoulder centre). Actuator 1 turns the
  swing yoke directly (swing = a1); actuator 2, also in the torso, turns a crank whose coupler
  drives the arm about its pitch axis, so pitch depends on both actuators;
- eye pitch and eyelid: planar 4-bars from servos behind the eyes;
- jaw: the lower jaw is driven directly, the upper jaw follows through a planar 4-bar.

Each mechanism's loop-closure equation is solved numerically (a scan for the assembly branch,
then safeguarded Newton), giving forward kinematics (actuator -> functional) and the actuator
angle that realises a functional pose. The runtime's map functional -> actuator is fitted to
these (``olaf.runtime.show_maps``).

Link dimensions (chosen here to fit inside Olaf's head and shoulders; the paper gives none) are
the module constants below and are listed in docs/runtime.md. Angles in radians, lengths in metres.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

# ---------------------------------------------------------------------------------------------
# A scalar loop-closure solver: every mechanism here closes with one equation in one unknown.


def scan_solve(
    residual, rows: int, lo: float, hi: float, slope_sign: float, n_scan: int = 64, iters: int = 60
):
    """Roots x in [lo, hi] of residual(x) = 0 where d residual / dx has the sign ``slope_sign``.

    ``residual`` maps x of shape (rows, k) to (rows, k) (row n: mechanism state n). The interval is
    scanned on n_scan points for the first sign change in the wanted direction (the assembly
    branch), then refined by the Illinois variant of false position, which keeps the bracket.
    Rows without a root on that branch come back NaN.
    """
    xs = np.linspace(lo, hi, n_scan)
    r = residual(np.repeat(xs[None], rows, axis=0))
    s = np.sign(slope_sign)
    crossing = (s * r[:, :-1] <= 0) & (s * r[:, 1:] > 0)
    found = crossing.any(axis=1)
    k = np.argmax(crossing, axis=1)
    idx = np.arange(rows)
    a, b = xs[k], xs[k + 1]
    fa, fb = r[idx, k], r[idx, k + 1]
    kept = np.zeros(rows)  # +1: a was kept last time, -1: b was
    for _ in range(iters):
        denom = np.where(fb == fa, 1.0, fb - fa)
        x = np.clip(b - fb * (b - a) / denom, np.minimum(a, b), np.maximum(a, b))
        fx = residual(x[:, None])[:, 0]
        same_as_a = np.sign(fx) == np.sign(fa)
        # Illinois: halve the value of an end that survives twice, so both ends move.
        fa_next = np.where(same_as_a, fx, np.where(kept == 1, 0.5 * fa, fa))
        fb_next = np.where(same_as_a, np.where(kept == -1, 0.5 * fb, fb), fx)
        a, b = np.where(same_as_a, x, a), np.where(same_as_a, b, x)
        fa, fb = fa_next, fb_next
        kept = np.where(same_as_a, -1, 1)
        if np.all(np.abs(fx[found]) < 1e-15) or np.all(np.abs(b - a)[found] < 1e-13):
            break
    out = np.where(np.abs(fa) < np.abs(fb), a, b)
    return np.where(found, out, np.nan)


# ---------------------------------------------------------------------------------------------
# Planar 4-bar (eye pitch, eyelid, upper jaw).


def _e(angle):
    """Unit vector in a sagittal plane (x forward, z up) at an angle about +y (MuJoCo's sense:
    a positive angle turns +x toward -z)."""
    return np.stack((np.cos(angle), -np.sin(angle)), -1)


def _e_perp(angle):
    """d e / d angle."""
    return np.stack((-np.sin(angle), -np.cos(angle)), -1)


@dataclass(frozen=True)
class FourBar:
    """Planar 4-bar in a sagittal plane: input crank a about pivot A (the actuator), coupler b,
    output rocker c about pivot D = origin (the functional joint). theta0 and phi0 are the lever
    directions at actuator angle 0 and functional angle 0; the coupler closes the loop there, so
    (theta, phi) = (0, 0) is an assembly of the linkage."""

    name: str
    input_pivot: tuple[float, float]  # A (x, z), m, relative to the output pivot D
    crank: float  # a, m
    rocker: float  # c, m
    theta0: float  # rad
    phi0: float  # rad
    theta_range: tuple[float, float] = (-math.pi, math.pi)  # where to look for the actuator root
    phi_range: tuple[float, float] = (-math.pi, math.pi)

    @property
    def coupler(self) -> float:
        A = np.asarray(self.input_pivot)
        return float(np.linalg.norm(A + self.crank * _e(self.theta0) - self.rocker * _e(self.phi0)))

    def joints(self, theta, phi):
        """Crank tip P and rocker tip Q (..., 2)."""
        P = np.asarray(self.input_pivot) + self.crank * _e(self.theta0 + np.asarray(theta))
        Q = self.rocker * _e(self.phi0 + np.asarray(phi))
        return P, Q

    def residual(self, theta, phi):
        """Loop closure |P - Q|^2 - b^2 and its slopes in theta and phi."""
        P, Q = self.joints(theta, phi)
        d = P - Q
        r = (d * d).sum(-1) - self.coupler**2
        dr_dtheta = 2 * (d * self.crank * _e_perp(self.theta0 + np.asarray(theta))).sum(-1)
        dr_dphi = -2 * (d * self.rocker * _e_perp(self.phi0 + np.asarray(phi))).sum(-1)
        return r, dr_dtheta, dr_dphi

    @property
    def branch_theta(self) -> float:
        return float(np.sign(self.residual(0.0, 0.0)[1]))

    @property
    def branch_phi(self) -> float:
        return float(np.sign(self.residual(0.0, 0.0)[2]))

    def functional(self, theta) -> np.ndarray:
        """Forward kinematics: functional angle phi for actuator angles theta (N,)."""
        theta = np.atleast_1d(np.asarray(theta, dtype=float))
        res = lambda phi: self.residual(theta[:, None], phi)[0]  # noqa: E731
        return scan_solve(res, len(theta), *self.phi_range, self.branch_phi)

    def actuator(self, phi) -> np.ndarray:
        """The actuator angle theta that closes the loop at functional angles phi (N,)."""
        phi = np.atleast_1d(np.asarray(phi, dtype=float))
        res = lambda th: self.residual(th, phi[:, None])[0]  # noqa: E731
        return scan_solve(res, len(phi), *self.theta_range, self.branch_theta)

    def residual_scalar(self, theta: float, phi: float) -> tuple[float, float, float]:
        """residual() for one configuration in plain floats (the 600 Hz path: no numpy calls)."""
        ax, az = self.input_pivot
        t, f = self.theta0 + theta, self.phi0 + phi
        ct, st, cf, sf = math.cos(t), math.sin(t), math.cos(f), math.sin(f)
        dx = ax + self.crank * ct - self.rocker * cf
        dz = az - self.crank * st + self.rocker * sf
        r = dx * dx + dz * dz - self._coupler_sq
        dr_dtheta = 2 * self.crank * (-dx * st - dz * ct)
        dr_dphi = -2 * self.rocker * (-dx * sf - dz * cf)
        return r, dr_dtheta, dr_dphi

    @functools.cached_property
    def _coupler_sq(self) -> float:
        return self.coupler**2

    def actuator_warm(self, phi: float, theta_guess: float, tol: float = 1e-9):
        """actuator() by Newton from a nearby solution (the runtime's 600 Hz path), with the
        slopes (dr/dtheta, dr/dphi) there; falls back to the scan when Newton does not converge."""
        th = float(theta_guess)
        scale = self._coupler_sq
        for _ in range(4):
            r, dt, dp = self.residual_scalar(th, phi)
            if abs(r) < tol * scale:
                return th, dt, dp
            th -= r / dt
        th = float(self.actuator(np.array([phi]))[0])
        return (th, *self.residual_scalar(th, phi)[1:])

    def dactuator_dfunctional(self, theta, phi):
        """d theta / d phi along the loop (implicit function theorem)."""
        _, dt, dp = self.residual(theta, phi)
        return -dp / dt

    def transmission_angle(self, theta, phi):
        """Angle between coupler and rocker (rad); 90 deg is ideal, 0 or 180 a dead point."""
        P, Q = self.joints(theta, phi)
        d = P - Q
        lever = self.rocker * _e(self.phi0 + np.asarray(phi))
        c = (d * lever).sum(-1) / (np.linalg.norm(d, axis=-1) * self.rocker)
        return np.arccos(np.clip(c, -1, 1))


# ---------------------------------------------------------------------------------------------
# Spherical 5-bar (the arms).


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def direction(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """Unit vector from azimuth (about z, from +x toward +y) and elevation (toward +z), degrees."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


@dataclass(frozen=True)
class SphericalFiveBar:
    """The left arm's shoulder, in the torso frame at the shoulder centre O (x fwd, y out, z up).

    Five links, five revolute joints, every axis through O:
      ground -[u1 = y, actuator 1]- yoke -[w1 = R_y(s) x, arm pitch]- arm -[v]- coupler -[w2]-
      crank -[u2, actuator 2]- ground.
    The arm's orientation is R_y(s) R_x(p) (swing s, then pitch p: the MJCF's two joints); the
    yoke is turned by actuator 1 directly (s = a1). v = R_y(s) R_x(p) v0 is the coupler joint on
    the arm, w2 = R(u2, a2) w20 the one on the crank, and the coupler is a rigid arc gamma:

        loop closure  c(s, p, a2) = v . w2 - cos(gamma) = 0.

    gamma is the arc between v0 and w20, so (s, p, a1, a2) = 0 is an assembly. The right arm is
    the mirror image (y -> -y; its pitch axis is -x, as in the MJCF), which gives it the same map.
    """

    u2: np.ndarray  # actuator 2 axis (unit, torso frame)
    v0: np.ndarray  # coupler joint axis on the arm at s = p = 0
    w20: np.ndarray  # coupler joint axis on the crank at a2 = 0
    radius: float = 0.03  # m: the sphere the links lie on (only for lengths in reports/figures)
    a2_range: tuple[float, float] = (-math.pi, math.pi)
    p_range: tuple[float, float] = (-math.pi, math.pi)

    @property
    def gamma(self) -> float:
        return float(np.arccos(np.clip(self.v0 @ self.w20, -1, 1)))

    def coupler_point(self, s, p) -> np.ndarray:
        """v (..., 3): the coupler joint on the arm after swing s and pitch p."""
        s, p = np.asarray(s, dtype=float), np.asarray(p, dtype=float)
        x, y, z = self.v0
        cp, sp = np.cos(p), np.sin(p)
        ry, rz = cp * y - sp * z, sp * y + cp * z  # R_x(p) v0
        cs, ss = np.cos(s), np.sin(s)
        return np.stack((cs * x + ss * rz, ry + 0 * s, -ss * x + cs * rz), -1)  # R_y(s) ...

    def crank_point(self, a2) -> np.ndarray:
        """w2 (..., 3): the coupler joint on the crank after actuator 2 turns by a2."""
        a2 = np.asarray(a2, dtype=float)[..., None]
        u, w = self.u2, self.w20
        par = u * (u @ w)
        return par + np.cos(a2) * (w - par) + np.sin(a2) * np.cross(u, w)

    def residual(self, s, p, a2):
        """c(s, p, a2) and its slopes dc/ds, dc/dp, dc/da2."""
        s = np.asarray(s, dtype=float)
        v = self.coupler_point(s, p)
        w2 = self.crank_point(a2)
        y = np.array([0.0, 1.0, 0.0])
        w1 = np.stack((np.cos(s), 0 * s, -np.sin(s)), -1)  # R_y(s) x
        c = (v * w2).sum(-1) - math.cos(self.gamma)
        dc_ds = (np.cross(y, v) * w2).sum(-1)
        dc_dp = (np.cross(w1, v) * w2).sum(-1)
        dc_da2 = (v * np.cross(self.u2, w2)).sum(-1)
        return c, dc_ds, dc_dp, dc_da2

    @property
    def branch_a2(self) -> float:
        return float(np.sign(self.residual(0.0, 0.0, 0.0)[3]))

    @property
    def branch_p(self) -> float:
        return float(np.sign(self.residual(0.0, 0.0, 0.0)[2]))

    def functional(self, a1, a2):
        """Forward kinematics: (swing, pitch) for actuator angles (a1, a2), arrays (N,)."""
        a1 = np.atleast_1d(np.asarray(a1, dtype=float))
        a2 = np.atleast_1d(np.asarray(a2, dtype=float))
        res = lambda p: self.residual(a1[:, None], p, a2[:, None])[0]  # noqa: E731
        return a1.copy(), scan_solve(res, len(a1), *self.p_range, self.branch_p)

    def actuator(self, s, p):
        """Actuator angles (a1, a2) that realise (swing, pitch): a1 = s, a2 closes the loop."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        p = np.atleast_1d(np.asarray(p, dtype=float))
        res = lambda a2: self.residual(s[:, None], p[:, None], a2)[0]  # noqa: E731
        return s.copy(), scan_solve(res, len(s), *self.a2_range, self.branch_a2)

    @functools.cached_property
    def _frame(self):
        """Constants of the scalar path: v0, and w20 split along u2 (parallel, perpendicular,
        u2 x w20), as tuples of floats."""
        u, w = self.u2, self.w20
        par = u * (u @ w)
        return (
            tuple(map(float, self.v0)),
            tuple(map(float, par)),
            tuple(map(float, w - par)),
            tuple(map(float, np.cross(u, w))),
            math.cos(self.gamma),
        )

    def residual_scalar(self, s: float, p: float, a2: float):
        """residual() for one configuration in plain floats (the 600 Hz path: no numpy calls,
        each product written out: this runs a few times per physics substep)."""
        (x, y, z), (p0, p1, p2), (q0, q1, q2), (k0, k1, k2), cos_gamma = self._frame
        cp, sp, cs, ss = math.cos(p), math.sin(p), math.cos(s), math.sin(s)
        ry, rz = cp * y - sp * z, sp * y + cp * z  # R_x(p) v0; its d/dp is (-rz, ry)
        vx, vz = cs * x + ss * rz, -ss * x + cs * rz  # v = R_y(s) R_x(p) v0 = (vx, ry, vz)
        ca, sa = math.cos(a2), math.sin(a2)
        w0, w1, w2 = p0 + ca * q0 + sa * k0, p1 + ca * q1 + sa * k1, p2 + ca * q2 + sa * k2
        c = vx * w0 + ry * w1 + vz * w2 - cos_gamma
        dc_ds = vz * w0 - vx * w2  # dv/ds = (vz, 0, -vx)
        dc_dp = ss * ry * w0 - rz * w1 + cs * ry * w2  # dv/dp = (ss ry, -rz, cs ry)
        dc_da2 = vx * (ca * k0 - sa * q0) + ry * (ca * k1 - sa * q1) + vz * (ca * k2 - sa * q2)
        return c, dc_ds, dc_dp, dc_da2

    def actuator_warm(self, s: float, p: float, a2_guess: float, tol: float = 1e-9):
        """a2 by Newton from a nearby solution (the runtime's 600 Hz path), with the slopes
        (dc/ds, dc/dp, dc/da2) there; falls back to the scan when Newton does not converge."""
        a2 = float(a2_guess)
        for _ in range(4):
            r, cs, cp, ca = self.residual_scalar(s, p, a2)
            if abs(r) < tol:
                return a2, cs, cp, ca
            a2 -= r / ca
        a2 = float(self.actuator(np.array([s]), np.array([p]))[1][0])
        return (a2, *self.residual_scalar(s, p, a2)[1:])

    def jacobian(self, s, p, a2):
        """(d a2 / d s, d a2 / d p) along the loop; d a1 / d s = 1, d a1 / d p = 0."""
        _, cs, cp, ca = self.residual(s, p, a2)
        return -cs / ca, -cp / ca

    def transmission(self, s, p, a2):
        """|dc/dp| and |dc/da2| (both 1 at best, 0 at a singularity of FK resp. of the map)."""
        _, _, cp, ca = self.residual(s, p, a2)
        return np.abs(cp), np.abs(ca)

    def link_arcs(self) -> dict[str, float]:
        """The spherical links' dimensions: arcs (rad) between consecutive joint axes."""
        y, x = np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])

        def arc(a, b):
            return float(np.arccos(np.clip(_unit(a) @ _unit(b), -1, 1)))

        return {
            "ground (u1-u2)": arc(y, self.u2),
            "yoke (u1-w1)": arc(y, x),
            "arm (w1-v)": arc(x, self.v0),
            "coupler (v-w2)": self.gamma,
            "crank (w2-u2)": arc(self.w20, self.u2),
        }


# ---------------------------------------------------------------------------------------------
# Olaf's linkages (our dimensions; see docs/runtime.md for the reasoning).

# Arm: actuator 2's axis lies in the horizontal plane, 15 deg forward of the shoulder's lateral
# axis (two servos side by side in the upper body, not a concentric drive). The coupler joints
# were placed by a search that minimised the cubic map's error subject to both transmission
# measures staying >= 0.4 over swing [-1.2, 1.2] x pitch [-0.5, 1.2], then rounded to whole
# degrees (coupler arc 69 deg; actuator 2 travels about 190 deg over the region).
ARM_LINKAGE = SphericalFiveBar(
    u2=direction(75.0, 0.0),
    v0=direction(129.0, 31.0),
    w20=direction(133.0, -38.0),
    radius=0.03,
)

# Eye pitch: the servo sits 28 mm behind and 6 mm below the eye carrier's pivot; both levers point
# up at rest; the 7 mm horn drives a 9 mm lever, a 1.3:1 reduction that gives the small servo
# holding torque at the eyes.
EYE_PITCH_LINKAGE = FourBar(
    name="eye_pitch",
    input_pivot=(-0.028, -0.006),
    crank=0.007,
    rocker=0.009,
    theta0=-math.pi / 2,
    phi0=-math.pi / 2,
)

# Eyelid: a 9 mm lever on the lid's pivot (coaxial with the eyes), driven from a servo 20 mm
# behind it by an 8 mm horn. At rest (lid open) both levers lean back (by 0.95 and 0.9 rad from
# vertical) so that the 69 deg closing stroke swings them through the vertical, where the
# transmission is best; a grid search over these numbers minimised the first-order map's error.
EYELID_LINKAGE = FourBar(
    name="eyelid",
    input_pivot=(-0.020, 0.0),
    crank=0.008,
    rocker=0.009,
    theta0=-math.pi / 2 - 0.95,
    phi0=-math.pi / 2 - 0.9,
)

# Jaw: the lower jaw (input, direct drive) carries a 10 mm lever pointing straight back; the
# upper jaw pivots 30 mm above and 6 mm behind the lower jaw's pivot and carries a 24 mm lever
# pointing down and slightly forward (1.2 rad below the forward axis). Opening the lower jaw by
# 0.6 rad lifts the upper jaw by 0.16 rad (the mouth opens at both lips); the transmission angle
# stays within 80-106 deg over the stroke (grid search).
JAW_LINKAGE = FourBar(
    name="upper_jaw",
    input_pivot=(0.006, -0.030),
    crank=0.010,
    rocker=0.024,
    theta0=math.pi,
    phi0=1.2,
)

"""Show functions (paper, "Show Functions"): mechanisms, functional <-> actuator maps, PD in
actuator space, and the jaw's costume feedforward.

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
angle that realises a functional pose. The runtime map functional -> actuator is a polynomial
fitted to uniform samples of the functional region (paper): first order per eye actuator, arm
swing direct, arm actuator 2 a full cubic in (swing, pitch). ``fit_report`` gives the errors.

Link dimensions (chosen here to fit inside Olaf's head and shoulders; the paper gives none) are
the module constants below and are listed in docs/runtime.md. Angles in radians, lengths in metres.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from olaf.robot import GROUPS

# Functional joints (robot.groups["show"]) and the actuator driving each, in the same order.
SHOW_JOINTS = GROUPS["show"]
SHOW_ACTUATORS = (
    "left_arm_1",
    "left_arm_2",
    "right_arm_1",
    "right_arm_2",
    "jaw",
    "eyebrow",
    "left_eye_yaw",
    "right_eye_yaw",
    "eye_pitch",
    "eyelid",
)
ARM = {"left": (0, 1), "right": (2, 3)}  # (swing, pitch) indices in SHOW_JOINTS
JAW, EYEBROW, LEFT_EYE_YAW, RIGHT_EYE_YAW, EYE_PITCH, EYELID = range(4, 10)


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
        """residual() for one configuration in plain floats (the 600 Hz path: no numpy calls)."""
        (x, y, z), par, perp, cross, cos_gamma = self._frame
        cp, sp, cs, ss = math.cos(p), math.sin(p), math.cos(s), math.sin(s)
        ry, rz = cp * y - sp * z, sp * y + cp * z  # R_x(p) v0
        dry, drz = -sp * y - cp * z, cp * y - sp * z  # d/dp
        v = (cs * x + ss * rz, ry, -ss * x + cs * rz)
        v_s = (-ss * x + cs * rz, 0.0, -cs * x - ss * rz)  # dv/ds
        v_p = (ss * drz, dry, cs * drz)  # dv/dp
        ca, sa = math.cos(a2), math.sin(a2)
        w2 = tuple(par[i] + ca * perp[i] + sa * cross[i] for i in range(3))
        w2_a = tuple(-sa * perp[i] + ca * cross[i] for i in range(3))  # dw2/da2

        def dot(a, b):
            return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

        return dot(v, w2) - cos_gamma, dot(v_s, w2), dot(v_p, w2), dot(v, w2_a)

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


# ---------------------------------------------------------------------------------------------
# Polynomial maps functional -> actuator, fitted to uniform samples of the functional region.


def exponents(dim: int, degree: int) -> tuple[tuple[int, ...], ...]:
    """All monomial exponents of total degree <= degree in dim variables (constant first)."""
    out = [e for e in itertools.product(range(degree + 1), repeat=dim) if sum(e) <= degree]
    return tuple(sorted(out, key=lambda e: (sum(e), tuple(-k for k in e))))


@dataclass(frozen=True)
class PolynomialMap:
    """a = sum_k coef_k prod_i f_i^e_ki: one actuator's angle from functional coordinates."""

    inputs: tuple[str, ...]
    powers: tuple[tuple[int, ...], ...]
    coef: np.ndarray

    @property
    def degree(self) -> int:
        return max(sum(e) for e in self.powers)

    def basis(self, f: np.ndarray) -> np.ndarray:
        f = np.atleast_2d(np.asarray(f, dtype=float))
        return np.stack([np.prod(f ** np.asarray(e), axis=1) for e in self.powers], axis=1)

    def __call__(self, f: np.ndarray) -> np.ndarray:
        """f: (N, len(inputs)) -> (N,)."""
        return self.basis(f) @ self.coef


def fit_polynomial(inputs, f: np.ndarray, a: np.ndarray, degree: int) -> PolynomialMap:
    """Least-squares fit of a (N,) by a full polynomial of the given degree in f (N, d)."""
    f = np.atleast_2d(np.asarray(f, dtype=float))
    if f.shape[0] == 1 and len(inputs) == 1:
        f = f.T
    powers = exponents(f.shape[1], degree)
    tmp = PolynomialMap(tuple(inputs), powers, np.zeros(len(powers)))
    coef, *_ = np.linalg.lstsq(tmp.basis(f), a, rcond=None)
    return PolynomialMap(tuple(inputs), powers, coef)


def uniform_samples(region: dict[str, tuple[float, float]], names, n: int, seed: int) -> np.ndarray:
    """n points drawn uniformly from the box region[name] (N, len(names))."""
    rng = np.random.default_rng(seed)
    lo = np.array([region[k][0] for k in names])
    hi = np.array([region[k][1] for k in names])
    return lo + (hi - lo) * rng.random((n, len(names)))


def grid_samples(region: dict[str, tuple[float, float]], names, per_axis: int) -> np.ndarray:
    """A regular grid over the box including its edges (what the reported errors are over)."""
    axes = [np.linspace(*region[k], per_axis) for k in names]
    return np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)


# Functional region of interest: the MJCF's joint ranges (rad). ``region_from_robot`` reads them.
DEFAULT_REGION = {
    "left_shoulder_swing": (-1.2, 1.2),
    "left_shoulder_pitch": (-0.5, 1.2),
    "right_shoulder_swing": (-1.2, 1.2),
    "right_shoulder_pitch": (-0.5, 1.2),
    "jaw": (0.0, 0.6),
    "eyebrow": (-0.3, 0.3),
    "left_eye_yaw": (-0.6, 0.6),
    "right_eye_yaw": (-0.6, 0.6),
    "eye_pitch": (-0.4, 0.4),
    "eyelid": (0.0, 1.2),
}


def region_from_robot(robot) -> dict[str, tuple[float, float]]:
    rng = robot.joint_range(list(SHOW_JOINTS))
    return {n: (float(lo), float(hi)) for n, (lo, hi) in zip(SHOW_JOINTS, rng, strict=True)}


@dataclass
class ShowMaps:
    """The runtime's functional -> actuator maps (paper): arm swing and the direct drives are
    the identity, arm actuator 2 a cubic in (swing, pitch), eye pitch and eyelid first order."""

    arm_a2: PolynomialMap  # a2(swing, pitch), shared by both arms (mirror images)
    eye_pitch: PolynomialMap
    eyelid: PolynomialMap
    region: dict[str, tuple[float, float]]

    def to_actuator(self, f: np.ndarray) -> np.ndarray:
        """Functional targets (N, 10) or (10,) in SHOW_JOINTS order -> actuator targets."""
        f = np.asarray(f, dtype=float)
        single = f.ndim == 1
        f = np.atleast_2d(f)
        a = f.copy()  # direct drives: arm swing, jaw, eyebrow, eye yaws
        for swing, pitch in ARM.values():
            a[:, pitch] = self.arm_a2(f[:, [swing, pitch]])
        a[:, EYE_PITCH] = self.eye_pitch(f[:, [EYE_PITCH]])
        a[:, EYELID] = self.eyelid(f[:, [EYELID]])
        return a[0] if single else a


def fit_show_maps(
    region: dict[str, tuple[float, float]] | None = None,
    n_arm: int = 4000,
    n_eye: int = 400,
    seed: int = 0,
    arm_degree: int = 3,
    eye_degree: int = 1,
) -> ShowMaps:
    """Sample the functional region uniformly, close every loop for the actuator angle that
    realises each sample, and fit the polynomials by least squares."""
    region = dict(region or DEFAULT_REGION)
    arm = uniform_samples(region, ("left_shoulder_swing", "left_shoulder_pitch"), n_arm, seed)
    _, a2 = ARM_LINKAGE.actuator(arm[:, 0], arm[:, 1])
    eyes = {}
    for j, (name, link) in enumerate(
        (("eye_pitch", EYE_PITCH_LINKAGE), ("eyelid", EYELID_LINKAGE))
    ):
        phi = uniform_samples(region, (name,), n_eye, seed + 1 + j)
        eyes[name] = fit_polynomial((name,), phi, link.actuator(phi[:, 0]), eye_degree)
    _check_closed("arm", a2)
    return ShowMaps(
        arm_a2=fit_polynomial(("swing", "pitch"), arm, a2, arm_degree),
        eye_pitch=eyes["eye_pitch"],
        eyelid=eyes["eyelid"],
        region=region,
    )


def _check_closed(name, values) -> None:
    if not np.all(np.isfinite(values)):
        raise ValueError(
            f"{name}: the linkage does not close on its branch somewhere in the functional region"
        )


@dataclass(frozen=True)
class FitError:
    """Errors of one fitted map over a grid of the region (rad): in actuator space (fit vs the
    exact loop closure) and in functional space (FK of the fitted command vs the target)."""

    actuator_max: float
    actuator_rms: float
    functional_max: float
    functional_rms: float


def fit_report(maps: ShowMaps, per_axis_2d: int = 61, per_axis_1d: int = 601) -> dict:
    """Fit errors over a regular grid of the functional region (edges included)."""
    r = maps.region
    out = {}
    f = grid_samples(r, ("left_shoulder_swing", "left_shoulder_pitch"), per_axis_2d)
    _, exact = ARM_LINKAGE.actuator(f[:, 0], f[:, 1])
    cmd = maps.arm_a2(f)
    _, p = ARM_LINKAGE.functional(f[:, 0], cmd)
    out["arm_2"] = _errors(cmd - exact, p - f[:, 1])
    for name, link, m in (
        ("eye_pitch", EYE_PITCH_LINKAGE, maps.eye_pitch),
        ("eyelid", EYELID_LINKAGE, maps.eyelid),
    ):
        phi = np.linspace(*r[name], per_axis_1d)
        cmd = m(phi[:, None])
        out[name] = _errors(cmd - link.actuator(phi), link.functional(cmd) - phi)
    return out


def _errors(da, df) -> FitError:
    return FitError(
        actuator_max=float(np.max(np.abs(da))),
        actuator_rms=float(np.sqrt(np.mean(da**2))),
        functional_max=float(np.max(np.abs(df))),
        functional_rms=float(np.sqrt(np.mean(df**2))),
    )


# What docs/runtime.md reports (rad, functional error over the whole region, rounded up from
# ``python -m olaf.runtime.show``); tests hold the fits to these.
REPORTED_FIT_ERROR = {"arm_2": 0.037, "eye_pitch": 0.0095, "eyelid": 0.0050}


# ---------------------------------------------------------------------------------------------
# The mechanisms together: exact actuator state (what the servos' encoders read) and Jacobian.


@dataclass
class MechanismJacobian:
    """J = d a / d q of the show functions: diagonal (each actuator's own joint) plus, per arm,
    d a2 / d swing (actuator 2 moves when the yoke swings). Stored sparse: it is applied twice
    per physics substep."""

    diag: np.ndarray  # (10,)
    arm_swing: np.ndarray  # (2,) d a2 / d swing, left and right
    rows: tuple[int, int] = (ARM["left"][1], ARM["right"][1])  # the a2 rows
    cols: tuple[int, int] = (ARM["left"][0], ARM["right"][0])  # the swing columns

    def apply(self, v: np.ndarray) -> np.ndarray:
        """J v (joint rates -> actuator rates)."""
        out = self.diag * v
        out[list(self.rows)] += self.arm_swing * v[list(self.cols)]
        return out

    def apply_transpose(self, tau: np.ndarray) -> np.ndarray:
        """J^T tau (actuator torques -> joint torques, by virtual work)."""
        out = self.diag * tau
        out[list(self.cols)] += self.arm_swing * tau[list(self.rows)]
        return out

    def dense(self) -> np.ndarray:
        J = np.diag(self.diag)
        J[list(self.rows), list(self.cols)] = self.arm_swing
        return J


class ShowMechanisms:
    """Actuator angles, rates and d a / d q of the 10 show functions from the functional joint
    state, by closing each loop (Newton warm-started from the previous call: 600 Hz)."""

    def __init__(self):
        self._arm_a2 = np.zeros(2)
        self._eye = np.zeros(2)  # eye pitch, eyelid actuator angles

    def reset(self, q: np.ndarray) -> None:
        """Solve from scratch (no warm start) at joint state q (10,)."""
        q = np.asarray(q, dtype=float)
        for i, (s, p) in enumerate(ARM.values()):
            self._arm_a2[i] = ARM_LINKAGE.actuator(q[[s]], q[[p]])[1][0]
        self._eye[0] = EYE_PITCH_LINKAGE.actuator(q[[EYE_PITCH]])[0]
        self._eye[1] = EYELID_LINKAGE.actuator(q[[EYELID]])[0]

    def state(self, q: np.ndarray, qd: np.ndarray):
        """(a, a_dot, J): actuator angles (10,), rates (10,), J = d a / d q (MechanismJacobian)."""
        q = np.asarray(q, dtype=float)
        a = q.copy()
        diag = np.ones(len(SHOW_JOINTS))
        swing = np.zeros(2)
        for i, (si, pi) in enumerate(ARM.values()):
            s, p = float(q[si]), float(q[pi])
            a2, cs, cp, ca = ARM_LINKAGE.actuator_warm(s, p, self._arm_a2[i])
            self._arm_a2[i] = a[pi] = a2
            swing[i], diag[pi] = -cs / ca, -cp / ca
        for k, (idx, link) in enumerate(((EYE_PITCH, EYE_PITCH_LINKAGE), (EYELID, EYELID_LINKAGE))):
            phi = float(q[idx])
            th, dt, dp = link.actuator_warm(phi, self._eye[k])
            self._eye[k] = a[idx] = th
            diag[idx] = -dp / dt
        J = MechanismJacobian(diag, swing)
        return a, J.apply(np.asarray(qd, dtype=float)), J


def forward_kinematics(a: np.ndarray) -> np.ndarray:
    """Functional pose (10,) that actuator angles a (10,) produce: every loop closed exactly."""
    a = np.asarray(a, dtype=float)
    f = a.copy()
    for swing, pitch in ARM.values():
        f[pitch] = ARM_LINKAGE.functional(a[[swing]], a[[pitch]])[1][0]
    f[EYE_PITCH] = EYE_PITCH_LINKAGE.functional(a[[EYE_PITCH]])[0]
    f[EYELID] = EYELID_LINKAGE.functional(a[[EYELID]])[0]
    return f


def upper_jaw_angle(q_jaw) -> np.ndarray:
    """The upper jaw's opening (rad, + = lifts) that the 4-bar couples to the lower jaw."""
    return -JAW_LINKAGE.functional(np.atleast_1d(q_jaw))


# ---------------------------------------------------------------------------------------------
# The costume on the jaw and the feedforward that compensates it.


@dataclass(frozen=True)
class CostumeModel:
    """Torque (N m, + opens) the costume's fabric puts on the jaw joint, q = 0 closed.

    - Tension: the 4-way-stretch fabric over the chin is tailored for a slightly open mouth, so
      closing stretches it and it pushes the jaw open; the push fades as the mouth opens and the
      fabric slackens: tension_torque * exp(-q / tension_decay).
    - Wrinkling: past wrinkle_onset the fabric at the mouth corners bunches against the boning
      and resists further opening, stiffening as it folds: -wrinkle_stiffness (q - onset)^2.

    Over the jaw's range the torque spans -0.37 to +0.25 N m: against a 3 N m/rad servo loop
    that is several degrees of jaw error, the tracking loss the paper reports.
    """

    tension_torque: float = 0.25  # N m at q = 0
    tension_decay: float = 0.20  # rad
    wrinkle_onset: float = 0.20  # rad
    wrinkle_stiffness: float = 2.5  # N m / rad^2

    def torque(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        fold = np.maximum(q - self.wrinkle_onset, 0.0)
        return (
            self.tension_torque * np.exp(-q / self.tension_decay) - self.wrinkle_stiffness * fold**2
        )


@dataclass(frozen=True)
class JawFeedforward:
    """tau_ff(q) = c0 + c1 q + c_cos cos(q) (paper), N m in the jaw actuator."""

    c0: float = 0.0
    c1: float = 0.0
    c_cos: float = 0.0

    def torque(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        return self.c0 + self.c1 * q + self.c_cos * np.cos(q)


def fit_jaw_feedforward(q: np.ndarray, tau: np.ndarray) -> tuple[JawFeedforward, float]:
    """Least-squares fit of the holding torques; returns the model and its RMS residual (N m)."""
    q, tau = np.asarray(q, dtype=float), np.asarray(tau, dtype=float)
    A = np.stack((np.ones_like(q), q, np.cos(q)), axis=1)
    c, *_ = np.linalg.lstsq(A, tau, rcond=None)
    ff = JawFeedforward(*map(float, c))
    return ff, float(np.sqrt(np.mean((ff.torque(q) - tau) ** 2)))


# ---------------------------------------------------------------------------------------------
# PD in actuator space, running at the physics rate.


@dataclass
class ServoGains:
    kp: np.ndarray
    kd: np.ndarray
    tau_max: np.ndarray

    @classmethod
    def from_robot(cls, robot) -> ServoGains:
        p = robot.actuator_params(list(SHOW_JOINTS))
        return cls(kp=p["kp"].copy(), kd=p["kd"].copy(), tau_max=p["tau_max"].copy())


@dataclass
class ShowController:
    """Functional targets -> actuator targets (fitted maps) -> PD per servo in actuator space
    (+ jaw feedforward) -> joint torques tau_q = J^T tau_a written to the show motors' ctrl.

    Targets arrive at the policy rate and are linearly interpolated over the substeps (first-order
    hold, as the backbone's). The costume's torque on the jaw is applied here too (it is part of
    the simulated world, not of the controller), through ``qfrc_applied``.
    """

    model: mujoco.MjModel
    maps: ShowMaps
    gains: ServoGains
    feedforward: JawFeedforward | None = None
    costume: CostumeModel | None = None
    decimation: int = 12
    mechanisms: ShowMechanisms = field(default_factory=ShowMechanisms)

    def __post_init__(self):
        m = self.model
        self.qpos_adr = np.array([m.joint(n).qposadr[0] for n in SHOW_JOINTS])
        self.dof_adr = np.array([m.joint(n).dofadr[0] for n in SHOW_JOINTS])
        self.ctrl_adr = np.array([m.actuator(n).id for n in SHOW_JOINTS])
        for i in self.ctrl_adr:
            if (
                m.actuator_biastype[i] != mujoco.mjtBias.mjBIAS_NONE
                or m.actuator_gainprm[i, 0] != 1
            ):
                raise ValueError(
                    f"show actuator {m.actuator(i).name!r} must be a motor (ctrl = torque); "
                    "build the model with olaf.runtime.show.with_show_motors"
                )
        self.jaw_dof = m.joint("jaw").dofadr[0]
        n = len(SHOW_JOINTS)
        self.target_prev = np.zeros(n)  # actuator space
        self.target_new = np.zeros(n)
        self.functional_target = np.zeros(n)
        self.actuator_pos = np.zeros(n)
        self.actuator_torque = np.zeros(n)

    def reset(self, data: mujoco.MjData, functional_target: np.ndarray | None = None) -> None:
        q = data.qpos[self.qpos_adr]
        self.mechanisms.reset(q)
        f = q.copy() if functional_target is None else np.asarray(functional_target, dtype=float)
        self.functional_target = f.copy()
        self.target_prev = self.target_new = self.maps.to_actuator(f)

    def set_targets(self, functional_target: np.ndarray, clip: bool = True) -> None:
        """New functional targets (10,) for the next policy step (clipped to the region the maps
        were fitted over, unless told otherwise)."""
        f = np.asarray(functional_target, dtype=float)
        lo = np.array([self.maps.region[n][0] for n in SHOW_JOINTS])
        hi = np.array([self.maps.region[n][1] for n in SHOW_JOINTS])
        self.functional_target = np.clip(f, lo, hi) if clip else f.copy()
        self.target_prev = self.target_new
        self.target_new = self.maps.to_actuator(self.functional_target)

    def substep(self, k: int, data: mujoco.MjData) -> None:
        """Torques of substep k (before mj_step)."""
        a_target = self.target_prev + (k + 1) / self.decimation * (
            self.target_new - self.target_prev
        )
        q, qd = data.qpos[self.qpos_adr], data.qvel[self.dof_adr]
        a, a_dot, J = self.mechanisms.state(q, qd)
        # The hold's slope is the target velocity: damping acts on the rate error, so a moving
        # target is not dragged behind by the D term.
        a_target_dot = (self.target_new - self.target_prev) / (
            self.decimation * self.model.opt.timestep
        )
        g = self.gains
        tau = g.kp * (a_target - a) + g.kd * (a_target_dot - a_dot)
        if self.feedforward is not None:
            tau[JAW] += float(self.feedforward.torque(a_target[JAW]))
        tau = np.clip(tau, -g.tau_max, g.tau_max)
        self.actuator_pos, self.actuator_torque = a, tau
        data.ctrl[self.ctrl_adr] = J.apply_transpose(tau)
        if self.costume is not None:
            data.qfrc_applied[self.jaw_dof] = float(self.costume.torque(q[JAW]))


# ---------------------------------------------------------------------------------------------
# Models: the runtime's (show servos as motors) and a face-and-arms test bench.


def _set_show_motors(spec: mujoco.MjSpec, limit: float = 50.0) -> None:
    """Turn the MJCF's show-function position servos into torque motors (ctrl = joint torque);
    the servo loop then runs in actuator space in ShowController. The actuator-space torque
    limits are applied there; this joint-space range is only a guard."""
    for name in SHOW_JOINTS:
        a = spec.actuator(name)
        a.set_to_motor()
        a.ctrllimited = True
        a.ctrlrange = [-limit, limit]
        a.forcelimited = False


def with_show_motors(robot) -> mujoco.MjModel:
    """Olaf for the runtime: the same MJCF and parameters as training, show servos as motors."""
    from olaf.robot import build_spec

    spec = build_spec(robot.xml_path, robot.params)
    _set_show_motors(spec)
    return spec.compile()


def bench_model(robot, gravity: bool = True) -> mujoco.MjModel:
    """The show functions alone: torso fixed in the world, backbone rigid at zero angles (legs
    straight, head upright). Measuring and tuning the show servos happens here, as on a bench."""
    from olaf.robot import GROUPS, build_spec

    spec = build_spec(robot.xml_path, robot.params)
    for key in list(spec.keys):
        spec.delete(key)
    spec.delete(spec.joint("root"))
    for name in GROUPS["backbone"]:
        spec.delete(spec.actuator(name))
        spec.delete(spec.joint(name))
    _set_show_motors(spec)
    if not gravity:
        spec.option.gravity = [0.0, 0.0, 0.0]
    return spec.compile()


def bench_controller(robot, costume: CostumeModel | None, feedforward=None):
    """(bench model, its show controller): the servos with the fitted maps and the robot's
    gains, the costume on the jaw, and the jaw feedforward if given."""
    model = bench_model(robot)
    ctrl = ShowController(
        model,
        fit_show_maps(region_from_robot(robot)),
        ServoGains.from_robot(robot),
        feedforward=feedforward,
        costume=costume,
    )
    return model, ctrl


def run_bench(
    controller: ShowController,
    data: mujoco.MjData,
    functional_targets: np.ndarray,
    substeps_per_target: int | None = None,
    clip: bool = True,
):
    """Drive the bench through a (T, 10) sequence of functional targets at the policy rate.
    Returns the joint positions (T, 10) and actuator torques (T, 10) after each target's step."""
    m = controller.model
    n = substeps_per_target or controller.decimation
    q_log, tau_log = [], []
    for f in functional_targets:
        controller.set_targets(f, clip=clip)
        for k in range(n):
            controller.substep(min(k, controller.decimation - 1), data)
            mujoco.mj_step(m, data)
        q_log.append(data.qpos[controller.qpos_adr].copy())
        tau_log.append(controller.actuator_torque.copy())
    return np.array(q_log), np.array(tau_log)


def measure_jaw_holding_torque(
    robot,
    costume: CostumeModel,
    angles: np.ndarray,
    hold_s: float = 1.0,
    average_s: float = 0.2,
    integral_gain: float = 0.3,
):
    """The paper's 'torque required to hold a set of uniformly sampled jaw angles', on the bench
    with the costume on and no feedforward. The servo's target is walked (integral action, as an
    operator jogging the jaw) until the jaw sits at each sampled angle; returns the measured
    angles and the mean actuator torque over the last average_s."""
    model, ctrl = bench_controller(robot, costume)
    dt_policy = model.opt.timestep * ctrl.decimation
    steps, avg = int(round(hold_s / dt_policy)), int(round(average_s / dt_policy))
    q_out, tau_out = [], []
    for angle in np.asarray(angles, dtype=float):
        data = mujoco.MjData(model)
        f = np.zeros(len(SHOW_JOINTS))
        f[JAW] = angle
        ctrl.reset(data, f)
        q_log, tau_log = [], []
        for _ in range(steps):
            q, tau = run_bench(ctrl, data, f[None], clip=False)
            q_log.append(q[0, JAW])
            tau_log.append(tau[0, JAW])
            f[JAW] += integral_gain * (angle - q[0, JAW])  # jog: the target may leave the range
        q_out.append(np.mean(q_log[-avg:]))
        tau_out.append(np.mean(tau_log[-avg:]))
    return np.array(q_out), np.array(tau_out)


def track_jaw(
    robot, costume: CostumeModel, feedforward: JawFeedforward | None, targets: np.ndarray
):
    """Follow a jaw target sequence (T,) at 50 Hz on the bench; returns the measured angles (T,)."""
    model, ctrl = bench_controller(robot, costume, feedforward)
    data = mujoco.MjData(model)
    f = np.zeros((len(targets), len(SHOW_JOINTS)))
    f[:, JAW] = targets
    ctrl.reset(data, f[0])
    q, _ = run_bench(ctrl, data, f)
    return q[:, JAW]


# ---------------------------------------------------------------------------------------------
# Report: ``python -m olaf.runtime.show``


def talk_jaw_targets(dt: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """(t, jaw target) of the 'hello' clip (a spoken line), padded with 0.5 s of rest."""
    from olaf.runtime.animation import ANIMATIONS_DIR, Clip

    clip = Clip.load(ANIMATIONS_DIR / "hello.yaml")
    t = np.arange(0.0, clip.duration + 0.5, dt)
    return t, np.array([clip.channels["jaw"](x) for x in t])


def jaw_study(robot, costume: CostumeModel | None = None, n_angles: int = 15) -> dict:
    """Measure the holding torques, fit tau_ff, and track the spoken line with and without it."""
    costume = costume or CostumeModel()
    angles = np.linspace(0.01, 0.59, n_angles)  # the jaw's range, clear of its hard stops
    q, tau = measure_jaw_holding_torque(robot, costume, angles)
    ff, rms = fit_jaw_feedforward(q, tau)
    t, target = talk_jaw_targets()
    q_pd = track_jaw(robot, costume, None, target)
    q_ff = track_jaw(robot, costume, ff, target)
    return {
        "costume": costume,
        "q": q,
        "tau": tau,
        "feedforward": ff,
        "fit_rms": rms,
        "t": t,
        "target": target,
        "q_pd": q_pd,
        "q_ff": q_ff,
        "rms_pd": float(np.sqrt(np.mean((q_pd - target) ** 2))),
        "rms_ff": float(np.sqrt(np.mean((q_ff - target) ** 2))),
        "max_pd": float(np.max(np.abs(q_pd - target))),
        "max_ff": float(np.max(np.abs(q_ff - target))),
    }


def main() -> None:
    from olaf.robot import load_robot

    robot = load_robot()
    region = region_from_robot(robot)
    deg = math.degrees
    print("Arm: spherical 5-bar (left; the right one is its mirror image)")
    for k, v in ARM_LINKAGE.link_arcs().items():
        print(
            f"  {k:16s} {deg(v):6.1f} deg   ({1e3 * ARM_LINKAGE.radius * v:5.1f} mm on a "
            f"{1e3 * ARM_LINKAGE.radius:.0f} mm sphere)"
        )
    f = grid_samples(region, ("left_shoulder_swing", "left_shoulder_pitch"), 41)
    _, a2 = ARM_LINKAGE.actuator(f[:, 0], f[:, 1])
    fk, ik = ARM_LINKAGE.transmission(f[:, 0], f[:, 1], a2)
    print(
        f"  actuator 2 over the region: {deg(a2.min()):.0f} .. {deg(a2.max()):.0f} deg; "
        f"transmission min |dc/dp| {fk.min():.2f}, |dc/da2| {ik.min():.2f}"
    )
    for link, name in ((EYE_PITCH_LINKAGE, "eye_pitch"), (EYELID_LINKAGE, "eyelid")):
        phi = np.linspace(*region[name], 201)
        th = link.actuator(phi)
        mu = np.degrees(link.transmission_angle(th, phi))
        print(
            f"{name}: 4-bar crank {1e3 * link.crank:.0f} mm, coupler {1e3 * link.coupler:.1f} mm,"
            f" rocker {1e3 * link.rocker:.0f} mm, ground {1e3 * np.hypot(*link.input_pivot):.1f}"
            f" mm; actuator {deg(th.min()):.1f} .. {deg(th.max()):.1f} deg; transmission "
            f"{mu.min():.0f} .. {mu.max():.0f} deg"
        )
    q = np.linspace(0.0, 0.6, 61)
    up = upper_jaw_angle(q)
    print(
        f"jaw: lower jaw direct; upper jaw 4-bar (crank {1e3 * JAW_LINKAGE.crank:.0f} mm, coupler "
        f"{1e3 * JAW_LINKAGE.coupler:.1f} mm, rocker {1e3 * JAW_LINKAGE.rocker:.0f} mm): lifts "
        f"{deg(up[-1]):.1f} deg at {deg(q[-1]):.0f} deg of opening"
    )
    maps = fit_show_maps(region)
    print("Fit errors over the whole functional region (grid, edges included), deg:")
    print(f"  {'map':10s} {'act max':>8s} {'act rms':>8s} {'func max':>9s} {'func rms':>9s}")
    for name, e in fit_report(maps).items():
        print(
            f"  {name:10s} {deg(e.actuator_max):8.3f} {deg(e.actuator_rms):8.3f} "
            f"{deg(e.functional_max):9.3f} {deg(e.functional_rms):9.3f}"
            f"   (reported bound {deg(REPORTED_FIT_ERROR[name]):.2f})"
        )
    print(
        f"  eye_pitch a = {maps.eye_pitch.coef[0]:+.4f} + {maps.eye_pitch.coef[1]:.4f} phi; "
        f"eyelid a = {maps.eyelid.coef[0]:+.4f} + {maps.eyelid.coef[1]:.4f} phi"
    )
    j = jaw_study(robot)
    ff = j["feedforward"]
    print(
        f"Jaw feedforward from {len(j['q'])} held angles: tau_ff = {ff.c0:+.4f} {ff.c1:+.4f} q "
        f"{ff.c_cos:+.4f} cos q  N m (fit rms {1e3 * j['fit_rms']:.1f} mN m over "
        f"{np.ptp(j['tau']):.3f} N m of range)"
    )
    print(
        f"  tracking the spoken line: rms {deg(j['rms_pd']):.2f} -> {deg(j['rms_ff']):.2f} deg, "
        f"max {deg(j['max_pd']):.2f} -> {deg(j['max_ff']):.2f} deg with the feedforward"
    )


if __name__ == "__main__":
    main()

"""The runtime's map functional -> actuator (paper): polynomials fitted to uniform samples of the
functional region, the exact actuator angle of each sample coming from its linkage's loop
closure. First order per eye actuator, arm swing direct, arm actuator 2 a full cubic in (swing,
pitch). ``fit_report`` gives the errors."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from olaf.runtime.linkages import ARM_LINKAGE, EYE_PITCH_LINKAGE, EYELID_LINKAGE
from olaf.runtime.mechanisms import ARM, EYE_PITCH, EYELID, SHOW_JOINTS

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
# ``python -m olaf.runtime.show_report``); tests hold the fits to these.
REPORTED_FIT_ERROR = {"arm_2": 0.037, "eye_pitch": 0.0095, "eyelid": 0.0050}

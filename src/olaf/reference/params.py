"""Generator parameters: path frame, walk cycle, standing poses, grids. Loaded from
``robots/olaf/reference.yaml`` (the numbers and their reasons live there)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from olaf.config import apply_overrides, from_dict, load_yaml, to_dict
from olaf.paths import ROBOTS_DIR

REFERENCE_YAML = ROBOTS_DIR / "olaf" / "reference.yaml"

# Bump when the generator's algorithm changes in a way the parameters do not capture: the cache key
# includes it, so old caches are rebuilt.
GENERATOR_VERSION = "6"


@dataclass
class PathFrameParams:
    time_constant: float = 1.0  # s, standing: convergence toward the feet
    max_distance: float = 0.25  # m, clamp of the frame's position to the torso
    max_yaw: float = 0.6  # rad, clamp of the frame's heading to the torso

    def __post_init__(self):
        if self.time_constant <= 0 or self.max_distance <= 0 or self.max_yaw <= 0:
            raise ValueError("path frame time_constant, max_distance, max_yaw must be > 0")


@dataclass
class WalkParams:
    period: float = 0.72  # s, one gait cycle (two steps)
    double_support: float = 0.25  # fraction of a step (period / 2) with both feet down
    stance_width: float | None = None  # m between the feet; None: from the `stand` keyframe
    step_height: float = 0.05  # m, apex of the swing bump added to the foot site
    swing_outward: float = 0.01  # m, sideways bulge of the swing path away from the other foot
    com_height: float = 0.455  # m, mean centre-of-mass height above the ground
    bob: float = 0.005  # m, CoM height oscillation amplitude (peak at mid single support)
    waddle_roll: float = 0.07  # rad, torso roll toward the stance foot at the extreme of the sway
    lean_per_speed: float = 0.12  # rad of forward torso pitch per m/s of forward speed
    heel_toe: bool = True  # False: flat-foot gait (the paper's ablation)
    heel_strike_angle: float = 0.15  # rad, toe up at heel strike, at full heel-toe speed
    toe_off_angle: float = 0.15  # rad, heel up at lift-off (the swing rolls it further)
    heel_toe_full_speed: float = 0.25  # m/s; the roll angles scale with |vx| up to this speed
    front_roll: float = 0.45  # fraction of double support in which the landing foot rolls flat
    rear_roll: float = 0.45  # last fraction of double support in which the rear foot rolls up
    zmp_travel: float = 0.02  # m, heel-to-toe ZMP travel along the stance foot in single support
    zmp_sharpness: float = 2.0  # exponent of the double-support ZMP transfer (2: smoothstep-like)
    dynamics_passes: int = 2  # re-plans of the CoM for the multibody ZMP offset (0: LIPM only)
    vx: list[float] = field(default_factory=lambda: [-0.2, -0.1, 0.0, 0.2, 0.4])
    vy: list[float] = field(default_factory=lambda: [-0.15, -0.075, 0.0, 0.075, 0.15])
    yaw_rate: list[float] = field(default_factory=lambda: [-0.8, -0.4, 0.0, 0.4, 0.8])
    n_phase: int = 50

    def __post_init__(self):
        for name in ("vx", "vy", "yaw_rate"):
            g = getattr(self, name)
            if len(g) < 2 or any(b <= a for a, b in zip(g, g[1:], strict=False)):
                raise ValueError(f"walk.{name} must be an increasing grid of >= 2 points, got {g}")
        if not 0 < self.double_support < 1:
            raise ValueError("walk.double_support must be in (0, 1)")
        if self.front_roll + self.rear_roll > 1:
            raise ValueError("walk.front_roll + walk.rear_roll must be <= 1")
        if self.n_phase < 8:
            raise ValueError("walk.n_phase must be >= 8")


@dataclass
class StandParams:
    roll: list[float] = field(default_factory=lambda: [-0.12, -0.06, 0.0, 0.06, 0.12])
    pitch: list[float] = field(default_factory=lambda: [-0.2, -0.1, 0.0, 0.12, 0.25])
    yaw: list[float] = field(default_factory=lambda: [-0.35, -0.175, 0.0, 0.175, 0.35])
    height: list[float] = field(default_factory=lambda: [0.33, 0.35, 0.37, 0.385, 0.40])

    def __post_init__(self):
        for name in ("roll", "pitch", "yaw", "height"):
            g = getattr(self, name)
            if len(g) < 2 or any(b <= a for a, b in zip(g, g[1:], strict=False)):
                raise ValueError(f"stand.{name} must be an increasing grid of >= 2 points, got {g}")


@dataclass
class IKParams:
    max_iters: int = 60
    tol: float = 1e-7  # m and rad, Newton stops below this residual
    damping: float = 1e-4  # damped least squares lambda
    pos_tol: float = 2e-3  # m, accepted foot position error (the requirement)
    rot_tol: float = 0.0174533  # rad (1 deg), accepted foot orientation error


@dataclass
class ReferenceParams:
    path_frame: PathFrameParams = field(default_factory=PathFrameParams)
    walk: WalkParams = field(default_factory=WalkParams)
    stand: StandParams = field(default_factory=StandParams)
    ik: IKParams = field(default_factory=IKParams)
    workers: int = 2  # processes for offline generation (0 or 1: in this process)

    def generator_dict(self) -> dict:
        """The parameters that shape the generated library (what the cache key hashes)."""
        d = to_dict(self)
        d.pop("workers")
        d.pop("path_frame")  # online only
        return d

    def generator_hash(self) -> str:
        blob = json.dumps(self.generator_dict(), sort_keys=True) + GENERATOR_VERSION
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def load_reference_params(
    path: str | Path | None = REFERENCE_YAML, overrides: Sequence[str] = ()
) -> ReferenceParams:
    """Parameters from ``reference.yaml`` (defaults where it is silent) plus dotted overrides."""
    cfg = ReferenceParams()
    if path is not None and Path(path).exists():
        cfg = from_dict(ReferenceParams, load_yaml(path))
    return apply_overrides(cfg, overrides)


def replace(cfg: ReferenceParams, **sections) -> ReferenceParams:
    """Copy with some sections' fields replaced: ``replace(p, walk={"heel_toe": False})``."""
    out = {}
    for name, changes in sections.items():
        if isinstance(changes, dict):
            out[name] = dataclasses.replace(getattr(cfg, name), **changes)
        else:
            out[name] = changes
    return dataclasses.replace(cfg, **out)

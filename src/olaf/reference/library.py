"""Offline: the gait and pose library, solved over a grid of control inputs and cached.

Walking: for every command (vx, vy, yaw rate) on the grid, the heel-toe cycle (gait.WalkCycle) is
sampled at n_phase phases and solved by whole-body IK; velocities come from the IK Jacobian, so
they are the exact time derivatives of the solved poses. Standing: feet fixed at the stance
positions, the torso at the commanded orientation and height, the CoM over the feet.

Everything is stored relative to the path frame. The cache file (npz) is keyed by a hash of the
model (MJCF + params.yaml) and the generator parameters and is rebuilt when either changes.

This module: the library type, its field layout, its key and its worst-case summary. The
solves are ``walk_solve`` and ``stand_solve`` (numpy frame helpers: ``np_frames``), the
parallel build ``build``, the npz file ``cache``.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from olaf.reference.params import ReferenceParams

WALK_FIELDS = {
    "torso_pos": 3, "torso_quat": 4, "torso_lin_vel": 3, "torso_ang_vel": 3,
    "leg_pos": 12, "leg_vel": 12, "contact": 2, "foot_pos": 6, "com": 3,
}  # fmt: skip
STAND_FIELDS = {
    "torso_pos": 3,
    "torso_quat": 4,
    "leg_pos": 12,
    "contact": 2,
    "foot_pos": 6,
    "com": 3,
}


class GeneratorError(RuntimeError):
    """The generator could not produce a valid reference (IK out of reach or tolerance)."""


@dataclass
class ReferenceLibrary:
    key: str
    params: ReferenceParams
    walk_axes: tuple[np.ndarray, ...]  # vx, vy, yaw_rate grids
    walk: dict[str, np.ndarray]  # field -> (n_vx, n_vy, n_yaw_rate, n_phase, dim)
    stand_axes: tuple[np.ndarray, ...]  # roll, pitch, yaw, height grids
    stand: dict[str, np.ndarray]  # field -> (n_roll, n_pitch, n_yaw, n_height, dim)
    stats: dict  # per-grid-point diagnostics and their worst cases
    build_seconds: float = 0.0

    @property
    def period(self) -> float:
        return self.params.walk.period

    @property
    def n_phase(self) -> int:
        return self.params.walk.n_phase


def library_key(robot, params: ReferenceParams) -> str:
    """Hash of the model (MJCF + params.yaml) and the generator parameters."""
    return hashlib.sha256((robot.content_hash() + params.generator_hash()).encode()).hexdigest()[
        :20
    ]


def summary(lib: ReferenceLibrary) -> dict:
    """Worst cases over the whole library (what docs/reference.md reports)."""
    w, s = lib.stats["walk"], lib.stats["stand"]
    return {
        "walk_ik_pos_err_mm": 1e3 * float(w["ik_pos_err"].max()),
        "walk_ik_rot_err_deg": float(np.degrees(w["ik_rot_err"].max())),
        "walk_zmp_margin_mm": 1e3 * float(w["zmp_margin"].min()),
        "walk_zmp_margin_dense_mm": 1e3 * float(w["zmp_margin_dense"].min()),
        "walk_zmp_tracking_mm": 1e3 * float(w["zmp_tracking"].max()),
        "walk_foot_distance_mm": 1e3 * float(w["foot_distance"].min()),
        "walk_swing_clearance_mm": 1e3 * float(w["swing_clearance"].min()),
        "walk_stance_slip_mm": 1e3 * float(w["stance_slip"].max()),
        "walk_joint_limit_margin_rad": float(w["joint_limit_margin"].min()),
        "walk_max_joint_vel_rad_s": float(w["max_joint_vel"].max()),
        "stand_ik_pos_err_mm": 1e3 * float(s["ik_pos_err"].max()),
        "stand_ik_rot_err_deg": float(np.degrees(s["ik_rot_err"].max())),
        "stand_com_margin_mm": 1e3 * float(s["com_margin"].min()),
        "stand_joint_limit_margin_rad": float(s["joint_limit_margin"].min()),
        "build_seconds": lib.build_seconds,
    }

"""Offline: the gait and pose library, solved over a grid of control inputs and cached.

Walking: for every command (vx, vy, yaw rate) on the grid, the heel-toe cycle (gait.WalkCycle) is
sampled at n_phase phases and solved by whole-body IK; velocities come from the IK Jacobian, so
they are the exact time derivatives of the solved poses. Standing: feet fixed at the stance
positions, the torso at the commanded orientation and height, the CoM over the feet.

Everything is stored relative to the path frame. The cache file (npz) is keyed by a hash of the
model (MJCF + params.yaml) and the generator parameters and is rebuilt when either changes.
"""

from __future__ import annotations

import concurrent.futures as cf
import itertools
import json
import multiprocessing as mp
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from olaf.config import from_dict, to_dict
from olaf.files import atomic_path
from olaf.reference import lipm, metrics
from olaf.reference.gait import (
    LEFT,
    RIGHT,
    WalkCycle,
    foot_geometry,
    rot_x,
    rot_y,
    rot_z,
)
from olaf.reference.ik import WholeBodyIK
from olaf.reference.params import ReferenceParams
from olaf.reference.support import contact_points, support_margin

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
    walk_axes: tuple[np.ndarray, np.ndarray, np.ndarray]  # vx, vy, yaw_rate grids
    walk: dict[str, np.ndarray]  # field -> (n_vx, n_vy, n_yaw_rate, n_phase, dim)
    stand_axes: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # roll, pitch, yaw, height
    stand: dict[str, np.ndarray]  # field -> (n_roll, n_pitch, n_yaw, n_height, dim)
    stats: dict  # per-grid-point diagnostics and their worst cases
    build_seconds: float = 0.0

    @property
    def period(self) -> float:
        return self.params.walk.period

    @property
    def n_phase(self) -> int:
        return self.params.walk.n_phase


# --- small frame helpers (numpy) ----------------------------------------------------------------


def mat_to_quat(R: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q if q[0] >= 0 else -q


def yaw_quat(yaw: np.ndarray) -> np.ndarray:
    z = np.zeros_like(yaw)
    return np.stack([np.cos(yaw / 2), z, z, np.sin(yaw / 2)], -1)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def to_path_frame(pos_xy: np.ndarray, yaw: np.ndarray, p_world: np.ndarray) -> np.ndarray:
    """World points (n, ..., 3) in the path frames (pos_xy (n, 2), yaw (n,))."""
    shape = (-1,) + (1,) * (p_world.ndim - 2)
    c, s = np.cos(yaw).reshape(shape), np.sin(yaw).reshape(shape)
    dx = p_world[..., 0] - pos_xy[:, 0].reshape(shape)
    dy = p_world[..., 1] - pos_xy[:, 1].reshape(shape)
    return np.stack([c * dx + s * dy, -s * dx + c * dy, p_world[..., 2]], -1)


def vec_to_path(yaw: np.ndarray, v: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], v[:, 2]], -1)


# --- walking ------------------------------------------------------------------------------------


def _ik_cycle(cycle: WalkCycle, t, ik: WholeBodyIK, ikp, command, seeds=None):
    """Whole-body IK and velocities at the sample times t (world frame)."""
    tg = cycle.targets(t)
    n, m = len(t), ik.m
    qpos, qvel = np.empty((n, m.nq)), np.zeros((n, m.nv))
    errs = np.empty((n, 3))
    q = None
    for i in range(n):
        seed = q if seeds is None else seeds[i]
        res = ik.solve(
            mat_to_quat(tg["torso_rot"][i]),
            tg["foot_pos"][i],
            tg["foot_rot"][i],
            tg["com"][i],
            seed=seed,
        )
        if res.pos_err > ikp.pos_tol or res.rot_err > ikp.rot_tol:
            raise GeneratorError(
                f"walk command {tuple(map(float, command))} phase {i / n:.3f}: foot IK error "
                f"{res.pos_err * 1e3:.2f} mm / {np.degrees(res.rot_err):.2f} deg (out of reach?); "
                "shrink the walk.vx/vy/yaw_rate grid or the stride (walk.period)"
            )
        q = res.qpos
        qpos[i], errs[i] = q, (res.pos_err, res.rot_err, res.com_err)
        v, qd = ik.velocity(
            q, tg["foot_vel"][i], tg["foot_ang_vel"][i], tg["com_vel"][i], tg["torso_ang_vel"][i]
        )
        qvel[i, 0:3], qvel[i, 3:6] = v, rot_matrix(q[3:7]).T @ tg["torso_ang_vel"][i]
        qvel[i, ik.leg_dof] = qd
    return tg, qpos, qvel, errs


def walk_qacc(cycle: WalkCycle, t: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """Accelerations of a sampled cycle by periodic central differences. The torso's world
    linear velocity is periodic only in the turning path frame, so it is differenced there."""
    dt = t[1] - t[0]
    acc = (np.roll(qvel, -1, 0) - np.roll(qvel, 1, 0)) / (2 * dt)
    _, yaw = cycle.path_pose(t)
    v = (qvel[:, 0] + 1j * qvel[:, 1]) * np.exp(-1j * yaw)
    dv = (np.roll(v, -1) - np.roll(v, 1)) / (2 * dt)
    a = (dv + 1j * cycle.wz * v) * np.exp(1j * yaw)
    acc[:, 0], acc[:, 1] = a.real, a.imag
    return acc


def zmp_offset(robot, cycle: WalkCycle, t, qpos, qvel):
    """Multibody ZMP of the solved samples (world) and its offset from the cart-table ZMP of
    the planned CoM, in the path frame (complex)."""
    zmp = metrics.multibody_zmp(robot, qpos, qvel, walk_qacc(cycle, t, qvel))
    off = zmp - cycle.zmp_world(t)
    _, yaw = cycle.path_pose(t)
    return zmp, (off[:, 0] + 1j * off[:, 1]) * np.exp(-1j * yaw)


def solve_walk_command(
    robot,
    params: ReferenceParams,
    command,
    n_phase: int | None = None,
    ik: WholeBodyIK | None = None,
    with_stats: bool = True,
) -> dict:
    """One walk cycle on the model: path-frame fields (n_phase, dim), full world qpos/qvel
    (n_phase, nq/nv) and diagnostics. Raises GeneratorError if the IK misses its tolerance.

    The CoM is planned by the periodic LIPM, solved by IK, and then re-planned
    `walk.dynamics_passes` times for the ZMP offset the full multibody dynamics add (swing legs,
    waddling torso), measured with mj_inverse: the final motion's multibody ZMP follows the
    reference, not just the pendulum's."""
    wp, ikp = params.walk, params.ik
    n = n_phase or wp.n_phase
    cycle = WalkCycle(wp, foot_geometry(robot), command)
    t = np.arange(n) * cycle.T / n
    ik = ik or WholeBodyIK(robot, ikp)
    seeds = None
    for k in range(wp.dynamics_passes + 1):
        tg, qpos, qvel, errs = _ik_cycle(cycle, t, ik, ikp, command, seeds)
        zmp, offset = zmp_offset(robot, cycle, t, qpos, qvel)
        if k < wp.dynamics_passes:
            cycle.correct_zmp(offset)
            seeds = qpos
    pos, yaw = cycle.path_pose(t)
    out = {
        "torso_pos": to_path_frame(pos, yaw, qpos[:, 0:3]),
        "torso_quat": canonical(quat_mul(yaw_quat(-yaw), qpos[:, 3:7])),
        "torso_lin_vel": vec_to_path(yaw, qvel[:, 0:3]),
        "torso_ang_vel": vec_to_path(yaw, tg["torso_ang_vel"]),
        "leg_pos": qpos[:, ik.leg_qpos],
        "leg_vel": qvel[:, ik.leg_dof],
        "contact": tg["contact"].astype(float),
        "foot_pos": to_path_frame(pos, yaw, tg["foot_pos"]).reshape(n, 6),
        "com": to_path_frame(pos, yaw, tg["com"]),  # the planned whole-body CoM
    }
    result = {"fields": out, "qpos": qpos, "qvel": qvel, "t": t, "cycle": cycle, "zmp": zmp}
    result["zmp_offset"] = offset
    if with_stats:
        result["stats"] = walk_stats(
            robot, qpos, qvel, tg["contact"], errs, cycle, ik, t, zmp, offset
        )
    return result


def zmp_margin_dense(cycle: WalkCycle, offset: np.ndarray, n: int = 200) -> np.ndarray:
    """Margins over n times of the cart-table ZMP plus the (interpolated) multibody offset."""
    tt = np.arange(n) * cycle.T / n
    off = lipm.FourierSeries(offset, cycle.T)(tt)
    _, yaw = cycle.path_pose(tt)
    off_w = off * np.exp(1j * yaw)
    zmp = cycle.zmp_world(tt) + np.stack([off_w.real, off_w.imag], -1)
    return support_margins(cycle, tt, zmp)


def support_margins(cycle: WalkCycle, t: np.ndarray, zmp: np.ndarray) -> np.ndarray:
    spheres = np.concatenate([cycle.sphere_centres(s, t) for s in (LEFT, RIGHT)], 1)
    r = cycle.foot.radius
    return np.array([support_margin(zmp[i], contact_points(spheres[i], r)) for i in range(len(t))])


def walk_stats(robot, qpos, qvel, contact, errs, cycle, ik, t, zmp, offset) -> dict:
    heights = metrics.foot_heights(robot, qpos)
    agree = metrics.contact_agreement(heights, contact)
    q = qpos[:, ik.leg_qpos]
    return {
        "ik_pos_err": float(errs[:, 0].max()),
        "ik_rot_err": float(errs[:, 1].max()),
        "com_err": float(errs[:, 2].max()),
        "zmp_margin": float(support_margins(cycle, t, zmp).min()),
        "zmp_margin_dense": float(zmp_margin_dense(cycle, offset).min()),
        "zmp_tracking": float(np.abs(zmp - cycle.zmp_reference(t)).max()),
        "foot_distance": float(metrics.foot_distance(robot, qpos).min()),
        "swing_clearance": metrics.swing_clearance(heights, contact),
        "stance_slip": metrics.stance_slip(robot, qpos, contact, periodic=False),
        "stance_max_height": agree["stance_max_height"],
        "joint_limit_margin": float(np.minimum(q - ik.lo, ik.hi - q).min()),
        "max_joint_vel": float(np.abs(qvel[:, ik.leg_dof]).max()),
    }


def rot_matrix(quat: np.ndarray) -> np.ndarray:
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, quat)
    return R.reshape(3, 3)


def canonical(q: np.ndarray) -> np.ndarray:
    """Quaternions with w >= 0 (the same rotation; neighbours then interpolate without flips)."""
    return np.where(q[..., :1] < 0, -q, q)


# --- standing -----------------------------------------------------------------------------------


def stand_targets(robot, params: ReferenceParams):
    """Foot site poses of the standing stance in the path frame: flat, facing forward, at
    +-stance_width/2 beside the origin (the midpoint between the feet)."""
    geom = foot_geometry(robot)
    w = params.walk.stance_width if params.walk.stance_width is not None else geom.stance_width
    foot_pos = np.array([[0.0, 0.5 * w, 0.0], [0.0, -0.5 * w, 0.0]])
    return foot_pos, np.stack([np.eye(3), np.eye(3)]), geom


def solve_stand_slice(
    robot, params: ReferenceParams, i_roll: int, ik: WholeBodyIK | None = None
) -> dict:
    """Standing poses for one roll value over the pitch x yaw x height grid (warm-started in
    grid order, so the result does not depend on how the work is split)."""
    sp, ikp = params.stand, params.ik
    ik = ik or WholeBodyIK(robot, ikp)
    foot_pos, foot_rot, geom = stand_targets(robot, params)
    roll = sp.roll[i_roll]
    shape = (len(sp.pitch), len(sp.yaw), len(sp.height))
    fields = {k: np.zeros(shape + (d,)) for k, d in STAND_FIELDS.items()}
    errs, margins, limits = np.zeros(shape + (2,)), np.zeros(shape), np.zeros(shape)
    com_xy = np.zeros(3)
    m = robot.model
    d = mujoco.MjData(m)
    for a, b in itertools.product(range(shape[0]), range(shape[1])):
        q = None  # each height sweep starts from `stand`; heights warm-start each other
        for c in range(shape[2]):
            R = rot_z(np.array(sp.yaw[b])) @ rot_y(np.array(sp.pitch[a])) @ rot_x(np.array(roll))
            res = ik.solve(mat_to_quat(R), foot_pos, foot_rot, com_xy, seed=q, torso_z=sp.height[c])
            if res.pos_err > ikp.pos_tol or res.rot_err > ikp.rot_tol:
                raise GeneratorError(
                    f"stand pose roll {roll} pitch {sp.pitch[a]} yaw {sp.yaw[b]} "
                    f"height {sp.height[c]}: "
                    f"foot IK error {res.pos_err * 1e3:.2f} mm / {np.degrees(res.rot_err):.2f} deg "
                    "(out of reach?); shrink the stand grid"
                )
            q = res.qpos
            idx = (a, b, c)
            fields["torso_pos"][idx] = q[0:3]
            fields["torso_quat"][idx] = canonical(q[3:7])
            fields["leg_pos"][idx] = q[ik.leg_qpos]
            fields["contact"][idx] = 1.0
            fields["foot_pos"][idx] = foot_pos.ravel()
            errs[idx] = res.pos_err, res.rot_err
            d.qpos[:] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            spheres = np.concatenate(
                [d.geom_xpos[robot.foot_geom_ids(s)] for s in ("left", "right")]
            )
            fields["com"][idx] = d.subtree_com[ik.torso]
            margins[idx] = support_margin(
                d.subtree_com[ik.torso][:2], contact_points(spheres, geom.radius)
            )
            limits[idx] = np.minimum(q[ik.leg_qpos] - ik.lo, ik.hi - q[ik.leg_qpos]).min()
    return {
        "fields": fields,
        "ik_pos_err": errs[..., 0],
        "ik_rot_err": errs[..., 1],
        "com_margin": margins,
        "joint_limit_margin": limits,
    }


# --- building, in parallel, and caching ---------------------------------------------------------

_WORKER: dict = {}


def _worker_state(xml_path: str, params_path: str, params_dict: dict):
    key = (xml_path, params_path, json.dumps(params_dict, sort_keys=True))
    if _WORKER.get("key") != key:
        from olaf.robot import load_robot

        robot = load_robot(xml_path, params_path)
        params = from_dict(ReferenceParams, params_dict)
        _WORKER.update(key=key, robot=robot, params=params, ik=WholeBodyIK(robot, params.ik))
    return _WORKER["robot"], _WORKER["params"], _WORKER["ik"]


def _walk_task(args):
    xml, pp, pd, command = args
    robot, params, ik = _worker_state(xml, pp, pd)
    r = solve_walk_command(robot, params, command, ik=ik)
    return r["fields"], r["stats"]


def _stand_task(args):
    xml, pp, pd, i_roll = args
    robot, params, ik = _worker_state(xml, pp, pd)
    return solve_stand_slice(robot, params, i_roll, ik=ik)


def _mp_context():
    """forkserver where the platform has it, else spawn: never a plain fork, which copies this
    process's threads' locks into the workers (C MuJoCo's rollout pool, torch's and CUDA's
    threads) and has crashed a worker at its first garbage collection. The workers import
    numpy and MuJoCo afresh (a second or two, once per library build), and the calling script
    as ``__mp_main__``: a script needs the usual ``if __name__ == "__main__"``."""
    if "forkserver" in mp.get_all_start_methods():
        return mp.get_context("forkserver")
    return mp.get_context("spawn")


class _Progress:
    def __init__(self, total: int, enabled: bool, label: str = "reference library"):
        self.total, self.enabled, self.label, self.n, self.t0 = (
            total,
            enabled,
            label,
            0,
            time.time(),
        )

    def update(self, what: str) -> None:
        self.n += 1
        if self.enabled:
            filled = int(30 * self.n / self.total)
            bar = "#" * filled + "-" * (30 - filled)
            dt = time.time() - self.t0
            sys.stderr.write(f"\r{self.label} [{bar}] {self.n}/{self.total} {what:<8} {dt:5.1f}s")
            if self.n == self.total:
                sys.stderr.write("\n")
            sys.stderr.flush()


def build_library(robot, params: ReferenceParams, progress: bool = True) -> ReferenceLibrary:
    """Solve the whole library (walking grid x phases, standing grid). Deterministic: every grid
    point is solved from the same seed whatever the number of workers."""
    t0 = time.time()
    wp, sp = params.walk, params.stand
    pd = to_dict(params)
    base = (str(robot.xml_path), str(robot.params_path), pd)
    commands = list(itertools.product(wp.vx, wp.vy, wp.yaw_rate))
    walk_args = [(*base, c) for c in commands]
    stand_args = [(*base, i) for i in range(len(sp.roll))]
    bar = _Progress(len(commands) + len(stand_args), progress)
    workers = max(1, min(params.workers, os.cpu_count() or 1))
    walk_res, stand_res = None, None
    if workers > 1:
        try:
            with cf.ProcessPoolExecutor(workers, mp_context=_mp_context()) as ex:
                walk_res = []
                for r in ex.map(_walk_task, walk_args, chunksize=4):
                    walk_res.append(r)
                    bar.update("walking")
                stand_res = []
                for r in ex.map(_stand_task, stand_args):
                    stand_res.append(r)
                    bar.update("standing")
        except cf.process.BrokenProcessPool:
            print(
                "olaf.reference: worker processes failed; generating in this process",
                file=sys.stderr,
            )
            walk_res, stand_res = None, None
            bar = _Progress(len(commands) + len(stand_args), progress)
    if walk_res is None:
        walk_res, stand_res = [], []
        for a in walk_args:
            walk_res.append(_walk_task(a))
            bar.update("walking")
        for a in stand_args:
            stand_res.append(_stand_task(a))
            bar.update("standing")

    gshape = (len(wp.vx), len(wp.vy), len(wp.yaw_rate))
    walk = {
        k: np.stack([f[k] for f, _ in walk_res]).reshape(gshape + (wp.n_phase, d))
        for k, d in WALK_FIELDS.items()
    }
    walk_stats = {k: np.array([s[k] for _, s in walk_res]).reshape(gshape) for k in walk_res[0][1]}
    stand = {k: np.stack([r["fields"][k] for r in stand_res]) for k in STAND_FIELDS}
    stand_stats = {
        k: np.stack([r[k] for r in stand_res])
        for k in ("ik_pos_err", "ik_rot_err", "com_margin", "joint_limit_margin")
    }
    stats = {"walk": walk_stats, "stand": stand_stats}
    return ReferenceLibrary(
        key=library_key(robot, params),
        params=params,
        walk_axes=tuple(np.asarray(g, dtype=float) for g in (wp.vx, wp.vy, wp.yaw_rate)),
        walk=walk,
        stand_axes=tuple(
            np.asarray(g, dtype=float) for g in (sp.roll, sp.pitch, sp.yaw, sp.height)
        ),
        stand=stand,
        stats=stats,
        build_seconds=time.time() - t0,
    )


def library_key(robot, params: ReferenceParams) -> str:
    """Hash of the model (MJCF + params.yaml) and the generator parameters."""
    import hashlib

    return hashlib.sha256((robot.content_hash() + params.generator_hash()).encode()).hexdigest()[
        :20
    ]


def cache_file(robot, params: ReferenceParams, cache_dir: str | Path | None = None) -> Path:
    from olaf.paths import CACHE_DIR

    return Path(cache_dir or CACHE_DIR) / f"reference_{library_key(robot, params)}.npz"


def save_library(lib: ReferenceLibrary, path: Path) -> None:
    arrays = {f"walk/{k}": v for k, v in lib.walk.items()}
    arrays.update({f"stand/{k}": v for k, v in lib.stand.items()})
    arrays.update({f"stats/walk/{k}": v for k, v in lib.stats["walk"].items()})
    arrays.update({f"stats/stand/{k}": v for k, v in lib.stats["stand"].items()})
    meta = {"key": lib.key, "params": to_dict(lib.params), "build_seconds": lib.build_seconds}
    arrays["meta"] = np.array(json.dumps(meta))
    with atomic_path(path) as tmp:  # a concurrent reader never sees a half-written file
        np.savez(tmp, **arrays)


def read_library(path: Path) -> ReferenceLibrary:
    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
        params = from_dict(ReferenceParams, meta["params"])
        walk = {k: z[f"walk/{k}"] for k in WALK_FIELDS}
        stand = {k: z[f"stand/{k}"] for k in STAND_FIELDS}
        stats = {"walk": {}, "stand": {}}
        for name in z.files:
            if name.startswith("stats/"):
                _, kind, k = name.split("/")
                stats[kind][k] = z[name]
    wp, sp = params.walk, params.stand
    return ReferenceLibrary(
        key=meta["key"],
        params=params,
        walk_axes=_axes(wp.vx, wp.vy, wp.yaw_rate),
        walk=walk,
        stand_axes=_axes(sp.roll, sp.pitch, sp.yaw, sp.height),
        stand=stand,
        stats=stats,
        build_seconds=meta["build_seconds"],
    )


def _axes(*grids) -> tuple[np.ndarray, ...]:
    return tuple(np.asarray(g, dtype=float) for g in grids)


def load_library(
    robot=None,
    params: ReferenceParams | None = None,
    cache_dir: str | Path | None = None,
    progress: bool = True,
    rebuild: bool = False,
) -> ReferenceLibrary:
    """The library for this model and these parameters: from the cache, or built (and cached)."""
    from olaf.reference.params import load_reference_params
    from olaf.robot import load_robot

    robot = robot or load_robot()
    params = params or load_reference_params()
    path = cache_file(robot, params, cache_dir)
    if path.exists() and not rebuild:
        try:
            return read_library(path)
        except Exception as e:  # a corrupt or foreign file: rebuild it
            print(f"olaf.reference: rebuilding unreadable cache {path.name}: {e}", file=sys.stderr)
    lib = build_library(robot, params, progress=progress)
    save_library(lib, path)
    return lib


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

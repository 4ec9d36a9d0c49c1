"""Offline: building the whole library, the walk commands and stand slices solved in worker
processes (forkserver, so the functions the workers run live at module level here), with a
progress bar and a fallback to this process when the workers fail."""

from __future__ import annotations

import concurrent.futures as cf
import itertools
import json
import multiprocessing as mp
import os
import sys
import time

import numpy as np

from olaf.config import from_dict, to_dict
from olaf.reference.ik import WholeBodyIK
from olaf.reference.library import STAND_FIELDS, WALK_FIELDS, ReferenceLibrary, library_key
from olaf.reference.params import ReferenceParams
from olaf.reference.stand_solve import solve_stand_slice
from olaf.reference.walk_solve import solve_walk_command
from olaf.robot import load_robot

_WORKER: dict = {}


def _worker_state(xml_path: str, params_path: str, params_dict: dict):
    key = (xml_path, params_path, json.dumps(params_dict, sort_keys=True))
    if _WORKER.get("key") != key:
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
    walk_res: list | None = None  # None: solve here, in this process
    stand_res: list | None = None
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
    if walk_res is None or stand_res is None:  # (both or neither)
        walk_res, stand_res = [], []
        for a in walk_args:
            walk_res.append(_walk_task(a))
            bar.update("walking")
        for st in stand_args:
            stand_res.append(_stand_task(st))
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

"""The library's npz cache: one file per library key (model + generator parameters) in
``olaf.paths.CACHE_DIR``, written atomically, read back, or built when missing or unreadable."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from olaf import paths
from olaf.config import from_dict, to_dict
from olaf.files import atomic_path
from olaf.reference.build import build_library
from olaf.reference.library import STAND_FIELDS, WALK_FIELDS, ReferenceLibrary, library_key
from olaf.reference.params import ReferenceParams, load_reference_params
from olaf.robot import load_robot


def cache_file(robot, params: ReferenceParams, cache_dir: str | Path | None = None) -> Path:
    return Path(cache_dir or paths.CACHE_DIR) / f"reference_{library_key(robot, params)}.npz"


def save_library(lib: ReferenceLibrary, path: Path) -> None:
    arrays = {f"walk/{k}": v for k, v in lib.walk.items()}
    arrays.update({f"stand/{k}": v for k, v in lib.stand.items()})
    arrays.update({f"stats/walk/{k}": v for k, v in lib.stats["walk"].items()})
    arrays.update({f"stats/stand/{k}": v for k, v in lib.stats["stand"].items()})
    meta = {"key": lib.key, "params": to_dict(lib.params), "build_seconds": lib.build_seconds}
    arrays["meta"] = np.array(json.dumps(meta))
    with atomic_path(path) as tmp:  # a concurrent reader never sees a half-written file
        # numpy's stub: a **dict of arrays might hold savez's bool keyword allow_pickle
        np.savez(tmp, **arrays)  # type: ignore[arg-type]


def read_library(path: Path) -> ReferenceLibrary:
    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
        params = from_dict(ReferenceParams, meta["params"])
        walk = {k: z[f"walk/{k}"] for k in WALK_FIELDS}
        stand = {k: z[f"stand/{k}"] for k in STAND_FIELDS}
        stats: dict[str, dict[str, np.ndarray]] = {"walk": {}, "stand": {}}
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

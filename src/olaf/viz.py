"""Rerun logging: the robot in 3D from its MuJoCo model, a reference ghost, and time series.

Entity paths (``<i>`` is the world index):

- ``world/ground``: the floor; ``world/env_<i>/robot/<body>``: measured body poses, with the
  body's geoms below it as ``<body>/ellipsoids`` (spheres too), ``boxes``, ``capsules``,
  ``cylinders``;
  ``world/env_<i>/reference/<body>``: the animation reference x_t as a translucent ghost.
- ``env_<i>/temperature`` (deg C, one series per backbone actuator) and
  ``env_<i>/temperature/T_max``; ``env_<i>/foot_vz`` (m/s, left and right sole);
  ``env_<i>/tracking_error/joints`` (deg, per joint) and ``env_<i>/tracking_error/mean``;
  ``env_<i>/command`` (g_t); ``env_<i>/reward/total`` and ``env_<i>/reward/terms`` (unweighted).

rerun is imported here only, when a logger is made.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import mujoco
import numpy as np

from olaf.config import ConfigError
from olaf.files import unique_path

ROBOT_RGBA = (0.85, 0.88, 0.95, 1.0)  # snow white: Olaf
GHOST_RGBA = (1.0, 0.55, 0.1, 0.35)


def viewer_available() -> bool:
    """Whether a spawned viewer can open a window: on Linux it needs an X11 or Wayland display
    (without one it dies, and every message sent to it waits for a connection that never comes)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def recording_path(asked: str | Path | None, default: Path, option: str = "--out") -> Path:
    """Where a rerun recording goes: the path asked for with ``option`` (its folder made), or
    ``default`` numbered so as not to overwrite an earlier one. A path that cannot be one is a
    ConfigError naming the option."""
    path = Path(asked) if asked else unique_path(default)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"{option} {path}: cannot make its folder ({e.strerror})") from None
    if path.is_dir():
        raise ConfigError(f"{option} {path} is a folder: name a file, e.g. {path / 'run.rrd'}")
    return path


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo quaternions are w, x, y, z; rerun's are x, y, z, w."""
    return np.concatenate([wxyz[..., 1:], wxyz[..., :1]], axis=-1)


def _rgba8(rgba) -> list[int]:
    return [int(round(255 * float(c))) for c in rgba]


def _rotate(wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vector v by the unit quaternion w, x, y, z."""
    w, u = wxyz[0], wxyz[1:]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def geom_instances(model: mujoco.MjModel, body: int, rgba=None) -> dict[str, dict[str, np.ndarray]]:
    """The geoms of one body, grouped by rerun shape kind, in the body frame.

    {kind: {"pos", "quat" (x, y, z, w), "colors" (RGBA8), and "half_sizes" or "lengths" and
    "radii"}}; kinds: ellipsoids (spheres too), boxes, capsules, cylinders. A capsule's "pos" is
    the centre of its first end cap (rerun's capsules run from their origin along +z). Planes,
    height fields and meshes are left out (the floor is drawn on its own).
    """
    g = mujoco.mjtGeom
    kinds: dict[str, dict[str, list]] = {}
    for gid in np.flatnonzero(model.geom_bodyid == body):
        gtype, size = int(model.geom_type[gid]), model.geom_size[gid]
        pos, quat = model.geom_pos[gid].copy(), model.geom_quat[gid]
        if gtype == g.mjGEOM_SPHERE:
            kind, dims = "ellipsoids", {"half_sizes": np.full(3, size[0])}
        elif gtype == g.mjGEOM_ELLIPSOID:
            kind, dims = "ellipsoids", {"half_sizes": size[:3]}
        elif gtype == g.mjGEOM_BOX:
            kind, dims = "boxes", {"half_sizes": size[:3]}
        elif gtype == g.mjGEOM_CAPSULE:
            kind, dims = "capsules", {"lengths": 2 * size[1], "radii": size[0]}
            pos = pos + _rotate(quat, np.array([0.0, 0.0, -size[1]]))
        elif gtype == g.mjGEOM_CYLINDER:  # centred, along z, as in MuJoCo
            kind, dims = "cylinders", {"lengths": 2 * size[1], "radii": size[0]}
        else:
            continue
        entry = kinds.setdefault(kind, {"pos": [], "quat": [], "colors": []})
        entry["pos"].append(pos)
        entry["quat"].append(_xyzw(quat))
        entry["colors"].append(_rgba8(model.geom_rgba[gid] if rgba is None else rgba))
        for k, v in dims.items():
            entry.setdefault(k, []).append(v)
    return {kind: {k: np.asarray(v) for k, v in e.items()} for kind, e in kinds.items()}


def body_shapes(rr, model: mujoco.MjModel, body: int, rgba=None) -> dict:
    """``geom_instances`` as rerun archetypes (all geoms of a kind in one: a small recording)."""
    out = {}
    for kind, e in geom_instances(model, body, rgba).items():
        common = {"quaternions": e["quat"], "colors": e["colors"]}
        if kind == "ellipsoids":
            out[kind] = rr.Ellipsoids3D(
                half_sizes=e["half_sizes"], centers=e["pos"], fill_mode="solid", **common
            )
        elif kind == "boxes":
            out[kind] = rr.Boxes3D(
                half_sizes=e["half_sizes"], centers=e["pos"], fill_mode="solid", **common
            )
        elif kind == "capsules":
            out[kind] = rr.Capsules3D(
                lengths=e["lengths"], radii=e["radii"], translations=e["pos"], **common
            )
        else:
            out[kind] = rr.Cylinders3D(
                lengths=e["lengths"],
                radii=e["radii"],
                centers=e["pos"],
                fill_mode="solid",
                **common,
            )
    return out


class RerunLog:
    """One rerun recording: to an .rrd file, a spawned viewer, or both.

    ``viewer_problem`` says why the viewer did not get the recording (no display, so none was
    spawned; or it could not be reached): the file, where there is one, has it all the same.
    """

    def __init__(
        self, model: mujoco.MjModel, path=None, spawn: bool = False, app_id: str = "olaf_rl"
    ):
        import rerun as rr

        self.rr, self.model = rr, model
        self.rec = rr.RecordingStream(app_id)
        self.viewer_problem: str | None = None
        sinks: list[rr.GrpcSink | rr.FileSink] = []
        if spawn and not viewer_available():
            self.viewer_problem = "no display (DISPLAY and WAYLAND_DISPLAY unset): no viewer"
        elif spawn:
            self.rec.spawn(connect=False)
            sinks.append(rr.GrpcSink())
        if path is not None:
            sinks.append(rr.FileSink(str(path)))
        self.rec.set_sinks(*sinks)
        self.body_names = [model.body(b).name for b in range(1, model.nbody)]
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.rec.log(
            "world/ground",
            rr.Boxes3D(
                centers=[[0, 0, -0.005]],
                half_sizes=[[10, 10, 0.005]],
                colors=[[90, 110, 130, 255]],
                fill_mode="solid",
            ),
            static=True,
        )

    def log_robot_model(self, root: str, rgba=None) -> None:
        """Static geoms of every body under ``root/<body>/<kind>`` (rgba None: model colors)."""
        for body, name in enumerate(self.body_names, start=1):
            for kind, shape in body_shapes(self.rr, self.model, body, rgba).items():
                self.rec.log(f"{root}/{name}/{kind}", shape, static=True)

    def set_offset(self, root: str, xyz) -> None:
        """Draw a world's robots shifted (worlds overlap in the simulator)."""
        self.rec.log(root, self.rr.Transform3D(translation=xyz), static=True)

    def series_names(self, path: str, names) -> None:
        self.rec.log(path, self.rr.SeriesLines(names=list(names)), static=True)

    def send(self, steps: np.ndarray, times: np.ndarray, bodies: dict, scalars: dict) -> None:
        """A block of steps at once, column-wise (far smaller files than one row per log call).

        ``bodies``: {root: (xpos (T, nbody, 3), xquat (T, nbody, 4) wxyz)}, bodies 1.. are
        logged as ``root/<body>``; ``scalars``: {path: values (T, k)}.
        """
        rr = self.rr
        index = [rr.TimeColumn("step", sequence=steps), rr.TimeColumn("sim_time", duration=times)]
        for root, (xpos, xquat) in bodies.items():
            q = _xyzw(xquat)
            for b, name in enumerate(self.body_names, start=1):
                cols = rr.Transform3D.columns(translation=xpos[:, b], quaternion=q[:, b])
                self.rec.send_columns(f"{root}/{name}", indexes=index, columns=cols)
        for path, values in scalars.items():
            values = np.asarray(values, dtype=np.float64).reshape(len(steps), -1)
            self.rec.send_columns(path, indexes=index, columns=rr.Scalars.columns(scalars=values))

    def close(self) -> None:
        try:
            self.rec.flush()
        except RuntimeError as e:  # the viewer's connection; the file sink is written regardless
            self.viewer_problem = f"the viewer could not be reached ({str(e).splitlines()[0]})"
        self.rec.disconnect()


class ReferenceKinematics:
    """Body poses of a robot placed at the reference (C MuJoCo forward kinematics, per world)."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.data = mujoco.MjData(model)

    def __call__(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(nworld, nq) -> xpos (nworld, nbody, 3), xquat (nworld, nbody, 4)."""
        xpos = np.empty((len(qpos), self.model.nbody, 3))
        xquat = np.empty((len(qpos), self.model.nbody, 4))
        for i, q in enumerate(qpos):  # a few worlds, for display only
            self.data.qpos[:] = q
            mujoco.mj_kinematics(self.model, self.data)
            xpos[i], xquat[i] = self.data.xpos, self.data.xquat
        return xpos, xquat

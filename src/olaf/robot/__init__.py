"""The Olaf robot: its MJCF with actuator parameters applied, and index maps read by name.

Nothing here knows a joint by its number: every group is a list of names, and every index array is
looked up from the compiled model. Add a joint to the MJCF and to ``GROUPS`` and everything that
uses the groups follows.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import yaml

from olaf.paths import ROBOTS_DIR

OLAF_DIR = ROBOTS_DIR / "olaf"
OLAF_XML = OLAF_DIR / "olaf.xml"
OLAF_PARAMS = OLAF_DIR / "params.yaml"

LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")

GROUPS: dict[str, tuple[str, ...]] = {
    "left_leg": tuple(f"left_{j}" for j in LEG_JOINTS),
    "right_leg": tuple(f"right_{j}" for j in LEG_JOINTS),
    "neck": ("neck_pitch", "neck_yaw", "neck_roll"),
    "arms": (
        "left_shoulder_swing",
        "left_shoulder_pitch",
        "right_shoulder_swing",
        "right_shoulder_pitch",
    ),
    "face": ("jaw", "eyebrow", "left_eye_yaw", "right_eye_yaw", "eye_pitch", "eyelid"),
}
GROUPS["legs"] = GROUPS["left_leg"] + GROUPS["right_leg"]
GROUPS["backbone"] = GROUPS["legs"] + GROUPS["neck"]
GROUPS["show"] = GROUPS["arms"] + GROUPS["face"]
GROUPS["all"] = GROUPS["backbone"] + GROUPS["show"]

# Bodies whose contact with the ground ends an episode (paper: "head, torso, upper legs, or arms").
TERMINATION_BODIES = ("torso", "head", "left_thigh", "right_thigh", "left_arm", "right_arm")
FEET = {"left": "left_foot", "right": "right_foot"}

# Per-actuator quantities that params.yaml provides for every class.
ACTUATOR_FIELDS = ("tau_max", "kp", "kd", "armature", "damping", "frictionloss")
THERMAL_FIELDS = ("alpha", "beta", "T_ambient")


@dataclass
class Robot:
    """A compiled Olaf model plus the name-based index maps everything else uses."""

    model: mujoco.MjModel
    params: dict
    xml_path: Path
    params_path: Path
    groups: dict[str, tuple[str, ...]] = field(default_factory=lambda: dict(GROUPS))
    # Edits beyond the MJCF and params.yaml (a terrain, ...), each spec -> None in order: what
    # ``spec()`` replays so that a model derived from this robot is built on the same scene.
    spec_edits: tuple = ()
    _body_ids: dict[str, int] = field(default_factory=dict, repr=False, compare=False)

    def spec(self) -> mujoco.MjSpec:
        """A fresh MjSpec that compiles to ``model``: the MJCF, the params and ``spec_edits``."""
        spec = build_spec(self.xml_path, self.params)
        for edit in self.spec_edits:
            edit(spec)
        return spec

    @property
    def joint_names(self) -> tuple[str, ...]:
        """All 25 actuated joints in actuator order (backbone first, then show functions)."""
        return tuple(self.model.actuator(i).name for i in range(self.model.nu))

    def _names(self, group: str | tuple[str, ...] | list[str]) -> tuple[str, ...]:
        if isinstance(group, str):
            if group not in self.groups:
                raise KeyError(f"unknown joint group {group!r}; known: {sorted(self.groups)}")
            return self.groups[group]
        return tuple(group)

    def qpos_ids(self, group) -> np.ndarray:
        return np.array(
            [self.model.joint(n).qposadr[0] for n in self._names(group)], dtype=np.int64
        )

    def dof_ids(self, group) -> np.ndarray:
        return np.array([self.model.joint(n).dofadr[0] for n in self._names(group)], dtype=np.int64)

    def actuator_ids(self, group) -> np.ndarray:
        return np.array([self.model.actuator(n).id for n in self._names(group)], dtype=np.int64)

    def joint_ids(self, group) -> np.ndarray:
        return np.array([self.model.joint(n).id for n in self._names(group)], dtype=np.int64)

    def joint_range(self, group) -> np.ndarray:
        """(n, 2) lower and upper limits in radians."""
        return self.model.jnt_range[self.joint_ids(group)].copy()

    def body_id(self, name: str) -> int:
        # a plain dict after the first lookup: compiled code (sim.compile) traces it as a constant
        if name not in self._body_ids:
            self._body_ids[name] = self.model.body(name).id
        return self._body_ids[name]

    def body_ids(self, names) -> np.ndarray:
        return np.array([self.body_id(n) for n in names], dtype=np.int64)

    def site_id(self, name: str) -> int:
        return self.model.site(name).id

    def collision_geom_ids(self, body: str) -> np.ndarray:
        """Geoms of one body that take part in collisions."""
        m = self.model
        b = self.body_id(body)
        ids = [
            g
            for g in range(m.ngeom)
            if m.geom_bodyid[g] == b and (m.geom_contype[g] or m.geom_conaffinity[g])
        ]
        return np.array(ids, dtype=np.int64)

    def foot_geom_ids(self, side: str) -> np.ndarray:
        """The heel and toe contact spheres of one foot ('left' or 'right')."""
        return self.collision_geom_ids(FEET[side])

    @property
    def foot_body_ids(self) -> np.ndarray:
        return self.body_ids([FEET["left"], FEET["right"]])

    @property
    def foot_site_ids(self) -> np.ndarray:
        return np.array([self.site_id(FEET["left"]), self.site_id(FEET["right"])], dtype=np.int64)

    @property
    def termination_body_ids(self) -> np.ndarray:
        return self.body_ids(TERMINATION_BODIES)

    @property
    def termination_geom_ids(self) -> np.ndarray:
        return np.concatenate([self.collision_geom_ids(b) for b in TERMINATION_BODIES])

    @property
    def floor_geom_id(self) -> int:
        return self.model.geom("floor").id

    def keyframe_qpos(self, name: str = "stand") -> np.ndarray:
        return self.model.key(name).qpos.copy()

    def default_joint_pos(self, group="backbone", key: str = "stand") -> np.ndarray:
        return self.keyframe_qpos(key)[self.qpos_ids(group)]

    def actuator_class(self, joint: str) -> dict:
        return self.params["actuator_classes"][self.params["joints"][joint]]

    def actuator_params(self, group="backbone") -> dict[str, np.ndarray]:
        """Per-joint actuator data as arrays in the group's order.

        Keys: tau_max, kp, kd, armature, damping, frictionloss, vel_derate, vel_max (inf where the
        class has no torque-speed curve), thermal_alpha, thermal_beta, thermal_T_ambient.
        """
        names = self._names(group)
        out: dict[str, list[float]] = {k: [] for k in ACTUATOR_FIELDS}
        out.update({"vel_derate": [], "vel_max": []})
        out.update({f"thermal_{k}": [] for k in THERMAL_FIELDS})
        for n in names:
            c = self.actuator_class(n)
            for k in ACTUATOR_FIELDS:
                out[k].append(float(c[k]))
            out["vel_derate"].append(float(c.get("vel_derate", np.inf)))
            out["vel_max"].append(float(c.get("vel_max", np.inf)))
            for k in THERMAL_FIELDS:
                out[f"thermal_{k}"].append(float(c["thermal"][k]))
        return {k: np.asarray(v, dtype=np.float64) for k, v in out.items()}

    @property
    def total_mass(self) -> float:
        return float(self.model.body_subtreemass[self.body_id("torso")])

    def content_hash(self) -> str:
        """Hash of the model file and its parameters (keys caches derived from the model)."""
        h = hashlib.sha256()
        h.update(self.xml_path.read_bytes())
        h.update(self.params_path.read_bytes())
        return h.hexdigest()[:16]


def load_params(path: Path = OLAF_PARAMS) -> dict:
    params = yaml.safe_load(Path(path).read_text())
    missing = [j for j in GROUPS["all"] if j not in params["joints"]]
    if missing:
        raise ValueError(f"{path}: no actuator class for joints {missing}")
    for name, cls in params["actuator_classes"].items():
        for k in ACTUATOR_FIELDS:
            if k not in cls:
                raise ValueError(f"{path}: actuator class {name!r} lacks {k!r}")
    return params


def apply_params(spec: mujoco.MjSpec, params: dict) -> None:
    """Write params.yaml's numbers into the MJCF spec: joint armature, damping, friction, actuator
    ranges and the servo gains of the show functions."""
    backbone = set(GROUPS["backbone"])
    for joint, cls_name in params["joints"].items():
        c = params["actuator_classes"][cls_name]
        j = spec.joint(joint)
        j.armature = c["armature"]
        j.damping[0] = c["damping"]
        j.frictionloss = c["frictionloss"]
        a = spec.actuator(joint)
        tau = c["tau_max"]
        if joint in backbone:
            # ctrl is the torque olaf.actuators computed; the range is a last guard, the pipeline
            # itself applies the (speed-dependent) limit.
            a.ctrlrange = [-tau, tau]
        else:
            a.set_to_position(kp=c["kp"], kv=c["kd"])
            a.forcelimited = True
            a.forcerange = [-tau, tau]


def build_spec(xml_path: Path = OLAF_XML, params: dict | None = None) -> mujoco.MjSpec:
    spec = mujoco.MjSpec.from_file(str(xml_path))
    apply_params(spec, params if params is not None else load_params())
    return spec


def load_robot(xml_path: Path | str = OLAF_XML, params_path: Path | str = OLAF_PARAMS) -> Robot:
    """Compile Olaf with its parameters. Cached: callers share one Robot (treat it as read-only)."""
    return _load_robot(Path(xml_path).resolve(), Path(params_path).resolve())


@functools.lru_cache(maxsize=4)
def _load_robot(xml_path: Path, params_path: Path) -> Robot:
    params = load_params(params_path)
    spec = build_spec(xml_path, params)
    model = spec.compile()
    robot = Robot(model=model, params=params, xml_path=xml_path, params_path=params_path)
    _check_consistency(robot)
    return robot


def _check_consistency(robot: Robot) -> None:
    m = robot.model
    names = robot.joint_names
    if names != GROUPS["all"]:
        raise ValueError(
            "olaf.xml actuators must be ordered backbone (legs, neck) then show functions, one per "
            f"joint with the joint's name; got {names}"
        )
    for i in range(m.nu):
        if m.joint(m.actuator_trnid[i, 0]).name != names[i]:
            raise ValueError(f"actuator {names[i]!r} does not drive the joint of the same name")


def standing_height(robot: Robot, key: str = "stand") -> float:
    """Top of the highest geom above the ground at a keyframe (the paper's 88.7 cm, no hair)."""
    m = robot.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(key).id)
    mujoco.mj_forward(m, d)
    top = -np.inf
    for g in range(m.ngeom):
        if m.geom_bodyid[g] == 0:
            continue
        R = d.geom_xmat[g].reshape(3, 3)
        s, t = m.geom_size[g], m.geom_type[g]
        if t == mujoco.mjtGeom.mjGEOM_SPHERE:
            ext = s[0]
        elif t == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            ext = np.sqrt(np.sum((R[2] * s) ** 2))
        elif t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            ext = abs(R[2, 2]) * s[1] + s[0]
        elif t == mujoco.mjtGeom.mjGEOM_BOX:
            ext = np.sum(np.abs(R[2] * s))
        elif t == mujoco.mjtGeom.mjGEOM_CYLINDER:
            ext = abs(R[2, 2]) * s[1] + np.sqrt(max(0.0, 1 - R[2, 2] ** 2)) * s[0]
        else:
            continue
        top = max(top, d.geom_xpos[g][2] + ext)
    return float(top)


def hold_stand_under_pd(robot: Robot, seconds: float = 3.0) -> dict[str, float]:
    """Hold `stand` with the backbone PD gains of params.yaml in C MuJoCo; report how it went."""
    m = robot.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
    p = robot.actuator_params("backbone")
    q0 = robot.default_joint_pos("backbone")
    qi, vi, ai = (
        robot.qpos_ids("backbone"),
        robot.dof_ids("backbone"),
        robot.actuator_ids("backbone"),
    )
    d.ctrl[robot.actuator_ids("show")] = robot.default_joint_pos("show")
    z0, dz = d.qpos[2], 0.0
    for _ in range(int(round(seconds / m.opt.timestep))):
        tau = p["kp"] * (q0 - d.qpos[qi]) - p["kd"] * d.qvel[vi]
        d.ctrl[ai] = np.clip(tau, -p["tau_max"], p["tau_max"])
        mujoco.mj_step(m, d)
        dz = max(dz, abs(d.qpos[2] - z0))
    tilt = np.degrees(np.arccos(np.clip(d.xmat[robot.body_id("torso")][8], -1, 1)))
    return {"max_height_change_m": float(dz), "final_tilt_deg": float(tilt)}

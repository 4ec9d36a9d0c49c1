"""The policy's observation s_t, g_t from C MuJoCo, computed by the training code itself.

There is one definition of what a policy observes: ``OlafEnv.read_state`` (the measured state,
expressed relative to the path frame) and the term functions of ``olaf.terms.observations``
assembled by ``ObservationManager`` (order, scale, clip). The runtime does not re-implement
either. ``MujocoEnvView`` is an env-like object with batch 1 whose simulator views are torch
tensors filled from ``mujoco.MjData`` and from the runtime's actuator pipeline
(``olaf.sim.native.NativeActuators``); the training code runs on it unchanged. Only the policy
group is built, with its noise off (a deployed policy sees the sensors, not training noise).

If ``OlafEnv.read_state`` starts to need another simulator quantity, building the view fails
loudly (AttributeError) and tests/test_runtime.py compares the two observations number by
number.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace
from typing import cast

import mujoco
import numpy as np
import torch

from olaf.env import OlafEnv
from olaf.kinds import task_kind
from olaf.managers.observation import ObservationManager
from olaf.starts import state_on_reference
from olaf.terrain import Terrain
from olaf.world_buffers import ActionHistory, JointIndex


class FootContacts:
    """Per-substep foot contact accumulation from C MuJoCo's contact list (the simulator's
    accumulators, for one world): any substep with a foot sphere on the floor, or the feet on
    each other."""

    def __init__(self, robot, model: mujoco.MjModel):
        left, right = robot.foot_geom_ids("left"), robot.foot_geom_ids("right")
        self.side = np.full(model.ngeom, -1, dtype=np.int64)
        self.side[left], self.side[right] = 0, 1
        self.floor = model.geom("floor").id
        self.foot = np.zeros(2, dtype=bool)
        self.foot_foot = False

    def clear(self) -> None:
        self.foot[:] = False
        self.foot_foot = False

    def accumulate(self, data: mujoco.MjData) -> None:
        if data.ncon == 0:
            return
        g = data.contact.geom[: data.ncon]
        s1, s2 = self.side[g[:, 0]], self.side[g[:, 1]]
        on_floor = (g[:, 0] == self.floor) | (g[:, 1] == self.floor)
        for side in (0, 1):
            self.foot[side] |= bool(np.any(on_floor & ((s1 == side) | (s2 == side))))
        self.foot_foot |= bool(np.any((s1 >= 0) & (s2 >= 0) & (s1 != s2)))


class MujocoEnvView:
    """What ``OlafEnv.read_state`` and the observation terms read, for one C MuJoCo world.

    Attributes mirror OlafEnv's: ``sim.views`` / ``sim.accum`` / ``sim.pipeline.params``,
    ``path_frame``, ``phase``, ``commands.command``, ``actions`` (a_{t-1}, a_{t-2}),
    ``q_default``, ``index``, ``cfg``, ``dt``, ``terrain``, ``reference``; ``state`` after
    ``read``. Besides ``read_state`` the runtime reuses OlafEnv's path-frame and gait-phase
    update and its placement of the robot on a reference.
    """

    def __init__(
        self, robot, model: mujoco.MjModel, task_cfg, actuators, policy_dt: float, reference
    ):
        self.cfg, self.robot, self.model = task_cfg, robot, model
        self.reference = reference  # the generator f (its period drives the gait phase)
        self.kind = task_cfg.kind
        self.task_kind = task_kind(task_cfg.kind)
        self.dt = float(policy_dt)
        self.num_envs, self.device = 1, torch.device("cpu")
        self.terrain = Terrain(task_cfg.terrain)
        self.index = JointIndex(robot, "cpu")
        n = len(robot.groups["backbone"])
        self.num_actions = n
        self.q_default = torch.tensor(robot.default_joint_pos("backbone"), dtype=torch.float32)
        self.backbone_qpos = torch.tensor(robot.qpos_ids("backbone"))
        self.stand_qpos = torch.tensor(robot.keyframe_qpos("stand"), dtype=torch.float32)
        self.backbone_dof_ids = torch.tensor(robot.dof_ids("backbone"))
        self.foot_sites = torch.tensor(robot.foot_site_ids)
        self.foot_bodies = torch.tensor(robot.foot_body_ids)
        self.foot_site_quat = torch.tensor(
            model.site_quat[robot.foot_site_ids], dtype=torch.float32
        )
        self.actions = ActionHistory(1, n, "cpu")
        self.phase = torch.zeros(1)
        self.path_frame = torch.zeros(1, 3)
        self.commands = SimpleNamespace(command=torch.zeros(1, len(_command_names(task_cfg))))
        self.qd_previous = torch.zeros(1, n)
        self.contacts = FootContacts(robot, model)
        f32 = torch.float32
        views = SimpleNamespace(
            qpos=torch.zeros(1, model.nq, dtype=f32),
            qvel=torch.zeros(1, model.nv, dtype=f32),
            site_xpos=torch.zeros(1, model.nsite, 3, dtype=f32),
            xquat=torch.zeros(1, model.nbody, 4, dtype=f32),
            temperature=actuators.temperature,  # torch views of the pipeline's state
        )
        accum = SimpleNamespace(
            torque_sq_mean=actuators.torque_sq_mean,
            foot_contact=torch.zeros(1, 2, dtype=torch.bool),
            foot_foot_contact=torch.zeros(1, dtype=torch.bool),
            foot_dvz_sq_clipped=torch.zeros(1, 2),  # impact reward only; not observed
        )
        self.sim = SimpleNamespace(
            views=views, accum=accum, pipeline=SimpleNamespace(params=actuators.params)
        )
        p = actuators.params  # nominal: the runtime does not randomize
        self.thermal_model = {k: p[f"thermal_{k}"][0] for k in ("alpha", "beta", "T_ambient")}
        policy_group = dataclasses.replace(task_cfg.observations["policy"], noise=False)
        self._data = None
        self.state = None
        self.observations: ObservationManager | None = None
        self._policy_group = policy_group

    # ---------------------------------------------------------------------------------------

    def load(self, data: mujoco.MjData) -> None:
        """Copy the simulator state into the views (float32, as the GPU simulator holds it)."""
        v = self.sim.views
        v.qpos[0] = torch.from_numpy(data.qpos)
        v.qvel[0] = torch.from_numpy(data.qvel)
        v.site_xpos[0] = torch.from_numpy(data.site_xpos)
        v.xquat[0] = torch.from_numpy(data.xquat)
        a = self.sim.accum
        a.foot_contact[0] = torch.from_numpy(self.contacts.foot)
        a.foot_foot_contact[0] = self.contacts.foot_foot

    def read(self, data: mujoco.MjData) -> None:
        """The measured state (``self.state``), by OlafEnv's own code."""
        self.load(data)
        OlafEnv.read_state(cast(OlafEnv, self))  # env-like: see the module docstring

    def advance(self, data: mujoco.MjData) -> None:
        """Gait phase and path frame after a physics step, by OlafEnv's own code (walking
        integrates the commanded path velocity, standing converges to the feet)."""
        self.load(data)
        OlafEnv.advance_phase_and_path_frame(cast(OlafEnv, self))

    def state_on_reference(self, ref, frame: torch.Tensor):
        """qpos, qvel (numpy) of the robot exactly on a reference, as training resets do."""
        qpos, qvel = state_on_reference(self, ref, frame)
        return qpos[0].double().numpy(), qvel[0].double().numpy()

    def observe(self) -> np.ndarray:
        """The policy group's vector for the current state, phase, path frame, g and actions."""
        return self._manager().compute()["policy"][0].double().numpy()

    @property
    def layout(self) -> list[tuple[str, int]]:
        """[(term, size)] of the policy group, as the export's metadata lists it."""
        return list(self._manager().layout["policy"])

    def _manager(self) -> ObservationManager:
        if self.observations is None:
            if self.state is None:  # the manager evaluates every term once to size it
                data = mujoco.MjData(self.model)
                mujoco.mj_resetDataKeyframe(self.model, data, self.model.key("stand").id)
                mujoco.mj_forward(self.model, data)
                self.read(data)
            self.observations = ObservationManager({"policy": self._policy_group}, self)
        return self.observations


def _command_names(task_cfg) -> tuple[str, ...]:
    return task_kind(task_cfg.kind).command_names


def check_layout(view_layout, policy_layout, task: str) -> None:
    """The policy's observation layout (its metadata) must be what this code computes."""
    a = [(n, int(k)) for n, k in view_layout]
    b = [(n, int(k)) for n, k in policy_layout]
    if a != b:
        diff = [f"{x} != {y}" for x, y in zip(a, b, strict=False) if x != y]
        raise ValueError(
            f"policy for {task}: observation layout {b} differs from the runtime's {a}"
            + (f" (first difference: {diff[0]})" if diff else " (different lengths)")
        )


def check_term_scales(task_cfg, raw_terms, task: str) -> None:
    """Scales and clips the export recorded must be the ones this task config applies (a policy
    trained with an observation override needs that override here too)."""
    terms = task_cfg.observations["policy"].terms
    for t in raw_terms or []:
        if not isinstance(t, dict) or t.get("name") not in terms:
            continue
        mine = terms[t["name"]]
        if "scale" in t and not np.isclose(float(t["scale"]), float(mine.scale)):
            raise ValueError(
                f"policy for {task}: term {t['name']} was scaled by {t['scale']} in training, "
                f"the task config here scales it by {mine.scale}"
            )
        if "clip" in t and (t["clip"] is None) != (mine.clip is None):
            raise ValueError(f"policy for {task}: term {t['name']} clip {t['clip']} != {mine.clip}")

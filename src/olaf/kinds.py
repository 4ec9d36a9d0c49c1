"""Task kinds: what makes a task standing or walking, in one class each.

A task's ``kind`` (``envs/<task>.yaml``) names its class: ``walk``, ``stand``, or
``"package.module:Class"`` for one defined anywhere else (a subclass of ``TaskKind``). The kind
owns:

- the control input g_t: its entries' names (``command_names``, the order of g_t in
  observations and exports) and how drawn commands are shaped (``shape_commands``);
- which entries index the reference library's grid, and the grid of its parameters
  (``reference_axes``, ``reference_grid``: the task config checks its ranges against it);
- the reference generator f (``generator``);
- the gait phase: where an episode starts it and how it advances (``start_phase``,
  ``next_phase``);
- the path frame's update (``step_path_frame``: walking integrates the commanded path
  velocity, standing converges to the feet), and which part of g_t is a path velocity
  (``path_velocity``: none for standing).

The environment, the command manager and the runtime call these and never test a kind's name.
"""

from __future__ import annotations

from typing import ClassVar

import torch

from olaf.config import ConfigError, import_named
from olaf.reference import path_frame as pf
from olaf.reference.cache import load_library
from olaf.reference.generator import StandGenerator, WalkGenerator
from olaf.reference.library import ReferenceLibrary
from olaf.reference.params import ReferenceParams
from olaf.rotations import quat_mul

NECK_COMMANDS = ("neck_pitch", "neck_yaw", "neck_roll")  # g_t starts with them for every kind


class TaskKind:
    """The interface; ``Walk`` and ``Stand`` are the paper's two policies."""

    name: ClassVar[str] = ""
    command_names: ClassVar[tuple[str, ...]] = ()
    # command entries that index the reference library's grid -> the grid axis of each (beyond
    # the grid the library clamps, so the reference would not follow the command)
    reference_axes: ClassVar[dict[str, str]] = {}

    def reference_grid(self, params: ReferenceParams):
        """The parameters of the library grid this kind's reference interpolates."""
        raise NotImplementedError

    def generator(self, library: ReferenceLibrary, robot, device="cpu"):
        """f(p_PF, g_t[, phi_t]) over a built library."""
        raise NotImplementedError

    def build_generator(
        self,
        robot,
        params: ReferenceParams | None = None,
        device="cpu",
        cache_dir=None,
        progress: bool = True,
        library: ReferenceLibrary | None = None,
    ):
        """The generator, building or loading the cached library first."""
        lib = library or load_library(robot, params, cache_dir=cache_dir, progress=progress)
        return self.generator(lib, robot, device)

    def shape_commands(self, g: torch.Tensor, cfg) -> torch.Tensor:
        """Commands drawn uniformly over ``cfg.ranges`` (CommandCfg), as this kind trains on
        them."""
        return g

    def start_phase(self, n: int, device) -> torch.Tensor:
        return torch.zeros(n, device=device)

    def next_phase(self, phase: torch.Tensor, dt: float, generator) -> torch.Tensor:
        return phase

    def step_path_frame(self, env) -> torch.Tensor:
        """The path frame after a physics step (``env``: an OlafEnv or the runtime's view)."""
        raise NotImplementedError

    def path_velocity(self, g: torch.Tensor) -> torch.Tensor | None:
        """The commanded path velocity (vx, vy, yaw rate) in g, or None where g commands none."""
        return None


class Walk(TaskKind):
    name = "walk"
    command_names = (*NECK_COMMANDS, "vx", "vy", "yaw_rate")
    reference_axes = {"vx": "vx", "vy": "vy", "yaw_rate": "yaw_rate"}
    velocity = slice(3, 6)  # where the path velocity sits in g

    def reference_grid(self, params):
        return params.walk

    def generator(self, library, robot, device="cpu"):
        return WalkGenerator(library, robot, device)

    def shape_commands(self, g, cfg):
        """A share ``zero_probability`` of the commands stands still (zero path velocity)."""
        if cfg.zero_probability > 0:
            still = torch.rand(g.shape[0], device=g.device) < cfg.zero_probability
            g[:, self.velocity] = torch.where(still[:, None], 0.0, g[:, self.velocity])
        return g

    def start_phase(self, n, device):
        return torch.rand(n, device=device)

    def path_velocity(self, g):
        return g[:, self.velocity]

    def next_phase(self, phase, dt, generator):
        return torch.remainder(phase + dt / generator.period, 1.0)

    def step_path_frame(self, env):
        return _path_frame_step(env, True, v_path=env.commands.command[:, self.velocity])


class Stand(TaskKind):
    name = "stand"
    command_names = (*NECK_COMMANDS, "torso_roll", "torso_pitch", "torso_yaw", "torso_height")
    reference_axes = {
        "torso_roll": "roll",
        "torso_pitch": "pitch",
        "torso_yaw": "yaw",
        "torso_height": "height",
    }

    def reference_grid(self, params):
        return params.stand

    def generator(self, library, robot, device="cpu"):
        return StandGenerator(library, robot, device)

    def step_path_frame(self, env):
        """The frame follows the feet."""
        v, n = env.sim.views, env.num_envs
        feet = v.site_xpos[:, env.foot_sites]
        feet_quat = quat_mul(v.xquat[:, env.foot_bodies], env.foot_site_quat.expand(n, -1, -1))
        return _path_frame_step(env, False, feet=feet, feet_quat=feet_quat)


def _path_frame_step(env, walking: bool, v_path=None, feet=None, feet_quat=None):
    """``olaf.reference.path_frame.step_path_frame`` for a task whose worlds all walk or all
    stand, clamped to the env's torsos."""
    qpos = env.sim.views.qpos
    return pf.step_path_frame(
        env.path_frame, walking, v_path, feet, feet_quat, qpos[:, 0:3], qpos[:, 3:7], env.dt,
        env.cfg.reference.path_frame,
    )  # fmt: skip


KINDS: dict[str, type[TaskKind]] = {"walk": Walk, "stand": Stand}
COMMAND_NAMES = {name: kind.command_names for name, kind in KINDS.items()}


def kind_class(name: str) -> type[TaskKind]:
    """The class a task's ``kind`` names; ConfigError (one line) if none."""
    if name in KINDS:
        return KINDS[name]
    if ":" in name:
        cls = import_named(name, f"kind={name}")
        if isinstance(cls, type) and issubclass(cls, TaskKind):
            return cls
        raise ConfigError(f"kind={name}: {cls!r} is not a TaskKind subclass")
    known = ", ".join(KINDS)
    raise ConfigError(f"unknown task kind {name!r}; known: {known}, or 'package.module:Class'")


def task_kind(name: str) -> TaskKind:
    return kind_class(name)()


def build_generator(robot, kind: str, params: ReferenceParams | None = None, **kwargs):
    """The generator for a task kind by name (``TaskKind.build_generator``'s keywords)."""
    return task_kind(kind).build_generator(robot, params, **kwargs)

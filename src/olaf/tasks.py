"""Task configuration: the schema of ``envs/*.yaml`` and how a task name becomes a config.

A task file composes the pieces with ``_include_`` (the reward set from ``rewards/``, shared
defaults from ``envs/common.yaml``) and overrides what differs. Every table of terms (rewards,
observations, terminations, events) maps a term name to its config; the term's function is the
``func`` field or, when that is empty, the name itself. ``python train.py task=olaf_walk
rewards.impact_reduction.weight=0`` is one ablation.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal

from olaf.config import (
    ConfigError,
    from_dict,
    load_config,
    require,
    require_at_least,
    require_durations,
    require_finite,
    require_interval,
    require_positive,
)
from olaf.kinds import task_kind
from olaf.paths import ENVS_DIR
from olaf.reference.params import ReferenceParams, load_reference_params
from olaf.task_migration import TASK_CONFIG_VERSION, migrate_task_config

OPEN = {"open": True}


@dataclass
class TermCfg:
    """One reward term: Table II's expression times its Table III weight."""

    weight: float = 0.0
    func: str = ""
    params: dict[str, Any] = field(default_factory=dict, metadata=OPEN)

    def __post_init__(self):
        require_finite("weight", self.weight)


@dataclass
class ObsTermCfg:
    func: str = ""
    scale: float = 1.0
    noise: float = 0.0  # half-width of uniform additive noise, in the term's units (before scale)
    clip: float | None = None  # after scale
    params: dict[str, Any] = field(default_factory=dict, metadata=OPEN)

    def __post_init__(self):
        require_finite("scale", self.scale)
        require_at_least("noise", self.noise, 0.0)
        if self.clip is not None:
            require_positive("clip", self.clip)


@dataclass
class ObsGroupCfg:
    terms: dict[str, ObsTermCfg] = field(default_factory=dict)
    noise: bool = True  # add the terms' noise (policy: yes; privileged critic: no)


@dataclass
class TerminationTermCfg:
    func: str = ""
    time_out: bool = False  # a time-out is a truncation: PPO bootstraps through it
    params: dict[str, Any] = field(default_factory=dict, metadata=OPEN)


@dataclass
class EventTermCfg:
    func: str = ""
    mode: Literal["startup", "reset", "interval"] = "reset"
    interval_s: tuple[float, float] = (10.0, 15.0)  # interval mode: next event drawn uniformly
    # interval mode, after a reset: false, the first event comes within interval_s, as every
    # later one (Isaac Lab's per-episode clock); true, anywhere in (0, interval_s[1]), a random
    # phase (as legged_gym's global push clock gives), so that episodes shorter than the
    # interval meet it too
    reset_phase: bool = False
    enabled: bool = True
    params: dict[str, Any] = field(default_factory=dict, metadata=OPEN)

    def __post_init__(self):
        if self.mode == "interval":
            require_durations("interval_s", self.interval_s)


@dataclass
class CommandCfg:
    """The control input g_t, sampled uniformly per dimension and resampled during episodes."""

    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)
    resample_s: tuple[float, float] = (3.0, 8.0)
    zero_probability: float = 0.0  # walking: share of commands that stand still (zero velocity)
    # time constant (s) of the first-order filter from a resampled command to g_t (0: g_t
    # jumps; managers/command.py says why it does not)
    smoothing_s: float = 0.25

    def __post_init__(self):
        for name, pair in self.ranges.items():
            require_interval(f"ranges.{name}", pair)
        require_durations("resample_s", self.resample_s)
        p = self.zero_probability
        require(0.0 <= p <= 1.0, "zero_probability", p, "a probability in [0, 1]")
        require_at_least("smoothing_s", self.smoothing_s, 0.0)


@dataclass
class ActionCfg:
    """a_t: backbone joint position targets as offsets from the default pose, times scale."""

    scale_legs: float = 0.5
    scale_neck: float = 0.5
    clip: float = 10.0

    def __post_init__(self):
        for name in ("scale_legs", "scale_neck", "clip"):
            require_positive(name, getattr(self, name))


@dataclass
class ThermalCfg:
    """Temperatures as the policy and the rewards see them (paper Table I, right half)."""

    clip: tuple[float, float] = (70.0, 85.0)
    T_max: float = 80.0

    def __post_init__(self):
        require_interval("clip", self.clip)
        require_finite("T_max", self.T_max)


@dataclass
class TerrainCfg:
    kind: Literal["flat", "rough"] = "flat"
    roughness_m: float = 0.02  # rough: peak-to-peak height of the bumps
    bump_size_m: float = 0.4  # rough: horizontal scale of the bumps
    size_m: float = 20.0  # rough: side of the square heightfield
    resolution_m: float = 0.05
    seed: int = 0


@dataclass
class SimCfg:
    num_envs: int = 8192  # the paper's, per GPU
    num_envs_cpu: int = 64  # used instead of num_envs when the device is the CPU
    device: str = "auto"  # auto: cuda if present, else cpu
    # physics: MuJoCo-Warp (batched kernels, the GPU's) or C MuJoCo (mujoco.rollout on CPU
    # threads, several times faster than Warp's CPU device); auto: warp on CUDA, mujoco on the CPU
    backend: Literal["auto", "warp", "mujoco"] = "auto"
    threads: int | None = None  # C MuJoCo's threads; None: every core this process may use
    decimation: int = 12  # 600 Hz physics under a 50 Hz policy
    nconmax: int | None = None  # contacts per world; None: the simulator's bound for Olaf
    njmax: int | None = None  # constraint rows per world; None: likewise
    seed: int = 0
    # finished worlds reset by mask, every step, no host sync (True) or by index (False);
    # None: by mask on CUDA, by index on the CPU (see docs/environment.md)
    reset_by_mask: bool | None = None
    # torch.compile the managers between physics and resets (path frame, commands, state,
    # reference, terminations, rewards) and the observations: a few fused kernels instead of
    # about a thousand small launches per step; costs a compile (tens of seconds) at start
    compile: bool = False
    # Record the whole environment step (physics, managers, resets, observations) as one CUDA
    # graph and replay it (olaf.step_graph): one graph launch instead of about 1,400, so the
    # step costs what the GPU computes, not what the host launches. CUDA and by-mask resets only
    cuda_graph: bool = False
    # Policy steps between recomputations of the inertia-derived constants (mjw.set_const's
    # INERT0: the inverse weights that scale contact softness) after randomized masses, centres
    # of mass and armatures; 0: at every reset (exact, and about a third of a step's physics
    # for all worlds each time, on the CPU). Subtree masses are recomputed at every reset.
    inertia_constants_every: int = 24
    # Mask resets (CUDA): draw the next episodes' commands, phases, path frames, references and
    # start states for all worlds once every this many policy steps, instead of at every step
    # (each step's mask reset then only copies the finished worlds' draws in; a world that
    # finishes twice between two draws starts twice from the same state). 0: every step.
    # Randomization and start temperatures are drawn at every reset either way.
    reset_pool_every: int = 0
    # The constraint solver's limits (None: the MJCF's, iterations 10 and ls_iterations 20).
    # MuJoCo-Warp iterates until the slowest world of the batch converges, so these bound what
    # the worst world costs every world; lower them only with the accuracy check of
    # docs/performance.md ("Solver settings").
    solver_iterations: int | None = None
    solver_ls_iterations: int | None = None

    def __post_init__(self):
        for name in ("num_envs", "num_envs_cpu", "decimation"):
            require_at_least(name, getattr(self, name), 1)
        require_at_least("threads", self.threads, 1, none="every core")
        for name in ("nconmax", "njmax", "solver_iterations", "solver_ls_iterations"):
            require_at_least(name, getattr(self, name), 1, none="the model's")
        require_at_least("inertia_constants_every", self.inertia_constants_every, 0)
        require_at_least("reset_pool_every", self.reset_pool_every, 0)


@dataclass
class ResetCfg:
    """Episodes start around the reference at a random phase: uniform noise of these half-widths."""

    joint_pos_noise: float = 0.03  # rad, backbone joints
    joint_vel_noise: float = 0.1  # rad/s
    root_vel_noise: float = 0.05  # m/s and rad/s, torso linear and angular velocity

    def __post_init__(self):
        for name in ("joint_pos_noise", "joint_vel_noise", "root_vel_noise"):
            require_at_least(name, getattr(self, name), 0.0)


@dataclass
class TaskCfg:
    # the schema's version (olaf.task_migration: how a stored older config is brought up to it)
    version: int = TASK_CONFIG_VERSION
    name: str = ""
    # standing or walking (olaf.kinds): walk, stand, or "package.module:Class" for another
    kind: str = "walk"
    episode_length_s: float = 20.0
    sim: SimCfg = field(default_factory=SimCfg)
    terrain: TerrainCfg = field(default_factory=TerrainCfg)
    # Generator and path-frame parameters; defaults from robots/olaf/reference.yaml.
    reference: ReferenceParams = field(default_factory=load_reference_params)
    commands: CommandCfg = field(default_factory=CommandCfg)
    reset: ResetCfg = field(default_factory=ResetCfg)
    actions: ActionCfg = field(default_factory=ActionCfg)
    thermal: ThermalCfg = field(default_factory=ThermalCfg)
    observations: dict[str, ObsGroupCfg] = field(default_factory=dict)
    rewards: dict[str, TermCfg] = field(default_factory=dict)
    # r_t = max(r_t, 0), not the paper's; envs/common.yaml says why it is off
    only_positive_rewards: bool = False
    terminations: dict[str, TerminationTermCfg] = field(default_factory=dict)
    events: dict[str, EventTermCfg] = field(default_factory=dict)

    def __post_init__(self):
        require_positive("episode_length_s", self.episode_length_s)
        kind = task_kind(self.kind)
        grid = kind.reference_grid(self.reference)
        for name, axis in kind.reference_axes.items():
            if name in self.commands.ranges:
                low, high = self.commands.ranges[name]
                values = getattr(grid, axis)
                inside = min(values) - 1e-9 <= low and high <= max(values) + 1e-9
                where = f"reference.{kind.name}.{axis}"
                expected = f"inside the reference grid [{min(values):g}, {max(values):g}] ({where})"
                require(inside, f"commands.ranges.{name}", [low, high], expected)


def available_tasks() -> list[str]:
    return sorted(p.stem for p in ENVS_DIR.glob("olaf_*.yaml"))


def task_path(name: str):
    path = ENVS_DIR / f"{name}.yaml"
    if not path.exists():
        raise ConfigError(f"unknown task {name!r}; available: {', '.join(available_tasks())}")
    return path


def for_device(cfg: TaskCfg, device: str) -> TaskCfg:
    """``cfg`` to run on ``device`` ("cpu", "cuda:0"). The recorded step (``sim.cuda_graph``) that a
    stored GPU run was trained with is a CUDA speed switch, not part of the task: elsewhere it is
    off, so a GPU run evaluates, plays and resumes on a CPU."""
    if cfg.sim.cuda_graph and not device.startswith("cuda"):
        return dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, cuda_graph=False))
    return cfg


def stored_task(stored: dict, source: str = "the checkpoint") -> TaskCfg:
    """A task config stored by a checkpoint, an export or a run's config.yaml (``source``, for
    the message), from any earlier version of the code (``olaf.task_migration``); ConfigError
    if it does not fit."""
    try:
        return from_dict(TaskCfg, migrate_task_config(stored))
    except ValueError as e:  # (ConfigError is one)
        raise ConfigError(f"task config stored in {source} does not fit this code: {e}") from None


def load_task(name: str, overrides=()) -> TaskCfg:
    """The task config of ``envs/<name>.yaml`` with dotted overrides applied."""
    cfg = load_config(TaskCfg, task_path(name), overrides)
    return cfg if cfg.name else dataclasses.replace(cfg, name=name)

"""What every policy experiment shares: loading a policy with its task, the evaluation setting of
the environment, a rollout loop that records what the metrics need.

Evaluation setting (``eval_task``): the nominal robot (no domain randomization), no pushes and
no costume disturbance forces unless an experiment asks for them, fixed start temperatures,
episodes longer than the run (no time-outs), sensor noise on the policy's observations kept (the
robot has it). A fall (termination) is counted and the world restarts on the reference.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import torch

os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")  # rsl-rl imports GitPython

from olaf.config import apply_overrides, load_yaml
from olaf.env import OlafEnv
from olaf.managers.command import nominal_command as nominal_of_ranges
from olaf.rl.checkpoint import (
    check_compatible,
    layout_hash,
    load_checkpoint,
    obs_layout,
    task_config,
)
from olaf.rl.export import load_actor, read_torchscript
from olaf.tasks import for_device, load_task, stored_task

RANDOMIZATION_EVENTS = (
    "randomize_friction",
    "randomize_masses",
    "randomize_actuators",
    "randomize_thermal",
)


class Policy:
    """A trained policy and the task it was trained on.

    ``path``: an Olaf RL checkpoint (``model_<n>.pt`` or a run directory, optimizer state not
    needed) or a TorchScript export (``policy.pt`` with its metadata; its task config comes from
    a ``config.yaml`` beside it or one level up, else the task's current YAML). ``overrides``
    (``key=value``) apply to the stored task config.
    """

    def __init__(self, path: str | Path, overrides=(), label: str | None = None):
        self.path = Path(path)
        self.overrides = list(overrides)
        self.scripted = None
        self.data = None
        if _is_torchscript(self.path):
            self.scripted, self.meta = read_torchscript(self.path)
            self.cfg = apply_overrides(_config_near(self.path, self.meta["task"]), self.overrides)
            self.infos = {"task": self.meta["task"], "code_revision": self.meta["code_revision"]}
            self.iterations = None
        else:
            self.path, self.data = load_checkpoint(self.path)
            self.cfg = task_config(self.data, self.overrides)
            self.infos = self.data["infos"]
            self.iterations = int(self.data.get("iter", -1)) + 1
        self.kind = self.cfg.kind
        self.label = label or _default_label(self.path)
        self.actor: torch.nn.Module | None = None  # bound to an env by make_env

    # What the policy was trained with (the ablations read these).
    def reward_weight(self, term: str) -> float:
        t = self.cfg.rewards.get(term)
        return 0.0 if t is None else float(t.weight)

    @property
    def heel_toe(self) -> bool:
        return bool(self.cfg.reference.walk.heel_toe)

    def describe(self) -> dict:
        return {
            "label": self.label,
            "path": str(self.path),
            "task": self.cfg.name,
            "kind": self.kind,
            "iterations": self.iterations,
            "code_revision": self.infos.get("code_revision"),
            "overrides": self.overrides,
        }

    def make_env(self, num_envs: int, device: str = "cpu", **setting):
        """The policy's task in the evaluation setting (``eval_task``), actor bound to it."""
        if device == "auto":
            device = "cuda:0" if torch.cuda.is_available() else "cpu"
        cfg = eval_task(self.cfg, device=device, **setting)
        env = OlafEnv(cfg, num_envs=num_envs, device=device)
        self._bind(env)
        return env

    def _bind(self, env) -> None:
        if self.scripted is not None:
            if self.meta["layout_hash"] != layout_hash(obs_layout(env), env.num_actions):
                raise ValueError(f"{self.path}: observation layout differs from the environment")
            self.actor = self.scripted.to(env.device)
            return
        from tensordict import TensorDict

        assert self.data is not None  # a checkpoint (not TorchScript): its dict
        check_compatible(self.path, self.data, self.cfg.name, obs_layout(env), env.num_actions)
        td = TensorDict(dict(env.obs), batch_size=[env.num_envs], device=env.device)
        self.actor = load_actor(self.data, td, env.num_actions).to(env.device)

    def act(self, obs: dict) -> torch.Tensor:
        if self.scripted is not None:
            return self.scripted(obs["policy"])[0]
        from tensordict import TensorDict

        n = obs["policy"].shape[0]
        assert self.actor is not None  # bound by make_env
        return self.actor(TensorDict(dict(obs), batch_size=[n], device=obs["policy"].device))


def _is_torchscript(path: Path) -> bool:
    if not path.is_file() or not zipfile.is_zipfile(path):
        return False
    with zipfile.ZipFile(path) as z:
        return any(n.endswith("extra/metadata.json") for n in z.namelist())


def _config_near(path: Path, task: str):
    for d in (path.parent, path.parent.parent):
        f = d / "config.yaml"
        if f.exists():
            return stored_task(load_yaml(f)["task"], str(f))
    print(f"note: no config.yaml near {path}; using envs/{task}.yaml", file=sys.stderr)
    return load_task(task)


def _default_label(path: Path) -> str:
    parts = path.resolve().parts
    return "/".join(parts[-2:]) if len(parts) >= 2 else path.name


def eval_task(
    cfg,
    seconds: float,
    device: str = "cpu",
    randomize: bool = False,
    pushes: bool = False,
    push_interval_s: tuple[float, float] | None = None,
    disturbances: bool = False,
    neck_T0: float = 45.0,
    legs_T0: float = 40.0,
    seed: int = 0,
):
    """The task config in the evaluation setting (see the module docstring)."""
    events = {}
    for name, ev in cfg.events.items():
        enabled = ev.enabled
        params = dict(ev.params)
        interval = ev.interval_s
        if name in RANDOMIZATION_EVENTS:
            enabled = enabled and randomize
        elif name == "push_torso":
            enabled = pushes
            interval = push_interval_s or interval
        elif name == "disturbance_forces":
            enabled = disturbances
        elif name == "initial_temperatures":
            params.update(neck=[neck_T0, neck_T0], legs=[legs_T0, legs_T0])
        events[name] = dataclasses.replace(ev, enabled=enabled, params=params, interval_s=interval)
    cfg = for_device(cfg, device)
    sim = dataclasses.replace(cfg.sim, device=device, seed=seed)
    return dataclasses.replace(cfg, events=events, sim=sim, episode_length_s=float(seconds) + 60.0)


class Recorder:
    """Per-step copies of named tensors, stacked to (T, N, ...) numpy arrays at the end. The
    copies stay on the simulation device until then (no host sync per step on a GPU)."""

    def __init__(self) -> None:
        self.rows: dict[str, list] = {}

    def add(self, **values) -> None:
        for k, v in values.items():
            self.rows.setdefault(k, []).append(v.detach().clone())

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: torch.stack(v).cpu().numpy() for k, v in self.rows.items()}


def rollout(env, policy: Policy, steps: int, command=None, record=None, stop=None, name=""):
    """Run ``steps`` policy steps. ``command(t) -> g`` (g_t for all worlds, or None: the task's
    own random resampling); ``record(env, terminated, truncated)`` after each step; ``stop()``
    ends early. A world that falls restarts on the reference with the temperatures it had (a
    fall does not cool the motors; the reset event would restart them cold). Prints progress on
    long runs. Returns (steps done, wall seconds)."""
    ids = torch.arange(env.num_envs, device=env.device)
    temperature = env.sim.views.temperature
    obs, t0, last_print, done = env.obs, time.time(), time.time(), 0
    with torch.inference_mode():
        for k in range(steps):
            if command is not None:
                g = torch.as_tensor(command(k * env.dt), dtype=torch.float32, device=env.device)
                obs = env.set_command(ids, g.expand(env.num_envs, -1))
            before = temperature.clone()
            obs, _, terminated, truncated, _ = env.step(policy.act(obs))
            if terminated.any():
                temperature.copy_(torch.where(terminated[:, None], before, temperature))
                # the policy's next input must see the hot motors too, not the reset's
                env.read_state()
                obs = env.obs = env.observations.compute()
            if record is not None:
                record(env, terminated, truncated)
            done = k + 1
            now = time.time()
            if now - last_print > 30.0:
                rate = done / (now - t0)
                print(
                    f"  [{name}] {done * env.dt:.0f}/{steps * env.dt:.0f} s simulated, "
                    f"ETA {(steps - done) / rate:.0f} s",
                    flush=True,
                )
                last_print = now
            if stop is not None and stop():
                break
    return done, time.time() - t0


def nominal_command(env) -> torch.Tensor:
    """g with every dimension at zero where its range contains it, else the range's middle."""
    return nominal_of_ranges(env.commands.low, env.commands.high)


def command_vector(env, **values) -> torch.Tensor:
    """The nominal g with some dimensions set by name (``neck_pitch=-0.7``)."""
    g = nominal_command(env).clone()
    for name, v in values.items():
        g[env.commands.names.index(name)] = float(v)
    return g


def classify(policies: list[Policy], is_variant, what: str) -> tuple[Policy, Policy]:
    """(ablated, full) of two policies from their configs; positional order when the configs
    do not tell them apart."""
    a, b = policies
    va, vb = is_variant(a), is_variant(b)
    if va and not vb:
        return a, b
    if vb and not va:
        print(f"note: second policy is the one {what}; swapped", file=sys.stderr)
        return b, a
    print(
        f"note: the configs do not tell which policy is {what}; taking the first", file=sys.stderr
    )
    return a, b

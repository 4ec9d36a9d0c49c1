"""Command manager: the control input g_t (paper eq. motion_generation), randomized across its
full range during training and resampled during episodes.

A resampled command is a target that g_t follows through a first-order filter
(``commands.smoothing_s``), as the Animation Engine's inputs are smooth at run time. Jumping,
g_t would move the neck reference by up to 1.6 rad in one step: the 40-weight neck term would
then outweigh every other reward for half a second, and the policy would learn to snap a heavy
head (and heat its neck) for a motion it never meets on the robot."""

from __future__ import annotations

import math

import torch

from olaf import worlds as W
from olaf.config import ConfigError
from olaf.kinds import TaskKind


class CommandManager:
    """g_t per world, laid out as the task kind says (``olaf.kinds``). Standing: neck targets,
    torso orientation (roll, pitch, yaw relative to the path frame), torso height. Walking: neck
    targets, path velocity (in the path frame)."""

    def __init__(self, cfg, kind: TaskKind, num_envs: int, device):
        names = kind.command_names
        missing = [n for n in names if n not in cfg.ranges]
        extra = [n for n in cfg.ranges if n not in names]
        if missing or extra:
            raise ConfigError(
                f"commands.ranges for a {kind.name} task needs exactly {list(names)}"
                f"{'; missing ' + str(missing) if missing else ''}"
                f"{'; unknown ' + str(extra) if extra else ''}"
            )
        self.kind, self.names, self.cfg, self.device = kind, names, cfg, device
        r = torch.tensor([cfg.ranges[n] for n in names], dtype=torch.float32, device=device)
        self.low, self.high = r[:, 0], r[:, 1]
        self.command = torch.zeros(num_envs, len(names), device=device)  # g_t
        self.target = torch.zeros(num_envs, len(names), device=device)  # what g_t moves to
        self.rate = torch.zeros(num_envs, len(names), device=device)  # dg/dt over the last step
        self.time_left = torch.zeros(num_envs, device=device)

    @property
    def dim(self) -> int:
        return len(self.names)

    def draw(self, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        """n fresh commands, uniform over the ranges and shaped by the task kind (walking: zero
        velocity with zero_probability), and their hold times."""
        g = self.low + (self.high - self.low) * torch.rand(n, self.dim, device=self.device)
        g = self.kind.shape_commands(g, self.cfg)
        return g, W.uniform(n, self.cfg.resample_s, self.device)

    def sample(self, env_ids: torch.Tensor) -> None:
        """Fresh targets for a selection of worlds (indices or a bool mask, ``olaf.worlds``)."""
        g, hold = self.draw(W.count(env_ids))
        W.assign(self.target, env_ids, g)
        W.assign(self.time_left, env_ids, hold)

    def start(self, env_ids, g: torch.Tensor, hold: torch.Tensor | float) -> None:
        """An episode's first command: g_t starts on it (nothing to move from)."""
        for x in (self.command, self.target):
            W.assign(x, env_ids, g)
        W.assign(self.rate, env_ids, 0.0)
        W.assign(self.time_left, env_ids, hold)

    def step(self, dt: float) -> None:
        """Resample the targets whose hold ran out, and move g_t toward its target. Drawn for
        all worlds and selected with a mask: no host synchronisation in the step (a draw is
        cheap; a nonzero() would stall the GPU)."""
        self.time_left -= dt
        self.sample(self.time_left <= 0)
        tau = self.cfg.smoothing_s
        if tau > 0:  # (0: g_t jumps, and a jump has no rate the reference could follow)
            move = (1.0 - math.exp(-dt / tau)) * (self.target - self.command)
            torch.div(move, dt, out=self.rate)
            self.command += move
        else:
            self.command.copy_(self.target)

    def set(self, env_ids, values: torch.Tensor) -> None:
        """Scripted commands (play, evaluation): g_t is these at once, held until told
        otherwise (a script that wants smooth inputs gives smooth values)."""
        self.start(env_ids, values, float("inf"))


# Fixed commands for playing and evaluating a policy (play.py, olaf.eval)


def nominal_command(low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    """Zero where the range contains it (stand still, look ahead), else the range's middle."""
    return torch.where((low <= 0) & (high >= 0), torch.zeros_like(low), 0.5 * (low + high))


def sweep_command(
    low: torch.Tensor, high: torch.Tensor, t: float, seconds_per_dim: float
) -> torch.Tensor:
    """g(t): one dimension at a time, nominal -> high -> low -> nominal, the others nominal."""
    g = nominal_command(low, high)
    k = int(t // seconds_per_dim) % len(low)
    s = (t % seconds_per_dim) / seconds_per_dim  # progress through dimension k, [0, 1)
    n, lo, hi = g[k], low[k], high[k]
    if s < 0.25:
        v = n + (hi - n) * (s / 0.25)
    elif s < 0.75:
        v = hi + (lo - hi) * ((s - 0.25) / 0.5)
    else:
        v = lo + (n - lo) * ((s - 0.75) / 0.25)
    g[k] = v
    return g

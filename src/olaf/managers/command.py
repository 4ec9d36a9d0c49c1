"""Command manager: the control input g_t (paper eq. motion_generation), randomized across its
full range during training and resampled during episodes."""

from __future__ import annotations

import torch

from olaf import worlds as W
from olaf.config import ConfigError

# g_t's layout per policy. Standing: neck targets, torso orientation (roll, pitch, yaw relative
# to the path frame), torso height. Walking: neck targets, path velocity (in the path frame).
COMMAND_NAMES = {
    "stand": (
        "neck_pitch",
        "neck_yaw",
        "neck_roll",
        "torso_roll",
        "torso_pitch",
        "torso_yaw",
        "torso_height",
    ),
    "walk": ("neck_pitch", "neck_yaw", "neck_roll", "vx", "vy", "yaw_rate"),
}
VELOCITY = slice(3, 6)  # walking: where the path velocity sits in g


class CommandManager:
    def __init__(self, cfg, kind: str, num_envs: int, device):
        names = COMMAND_NAMES[kind]
        missing = [n for n in names if n not in cfg.ranges]
        extra = [n for n in cfg.ranges if n not in names]
        if missing or extra:
            raise ConfigError(
                f"commands.ranges for a {kind} task needs exactly {list(names)}"
                f"{'; missing ' + str(missing) if missing else ''}"
                f"{'; unknown ' + str(extra) if extra else ''}"
            )
        self.kind, self.names, self.cfg, self.device = kind, names, cfg, device
        r = torch.tensor([cfg.ranges[n] for n in names], dtype=torch.float32, device=device)
        self.low, self.high = r[:, 0], r[:, 1]
        self.command = torch.zeros(num_envs, len(names), device=device)
        self.time_left = torch.zeros(num_envs, device=device)

    @property
    def dim(self) -> int:
        return len(self.names)

    def draw(self, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        """n fresh commands, uniform over the ranges (zero velocity with zero_probability), and
        their hold times."""
        g = self.low + (self.high - self.low) * torch.rand(n, self.dim, device=self.device)
        if self.kind == "walk" and self.cfg.zero_probability > 0:
            still = torch.rand(n, device=self.device) < self.cfg.zero_probability
            g[:, VELOCITY] = torch.where(still[:, None], 0.0, g[:, VELOCITY])
        return g, W.uniform(n, self.cfg.resample_s, self.device)

    def sample(self, env_ids: torch.Tensor) -> None:
        """Fresh commands for a selection of worlds (indices or a bool mask, ``olaf.worlds``)."""
        g, hold = self.draw(W.count(env_ids))
        W.assign(self.command, env_ids, g)
        W.assign(self.time_left, env_ids, hold)

    def step(self, dt: float) -> None:
        """Resample the worlds whose hold ran out. Drawn for all worlds and selected with a mask:
        no host synchronisation in the step (a draw is cheap; a nonzero() would stall the GPU)."""
        self.time_left -= dt
        self.sample(self.time_left <= 0)

    def set(self, env_ids, values: torch.Tensor) -> None:
        """Scripted commands (play, evaluation): hold these until told otherwise."""
        W.assign(self.command, env_ids, values)
        W.assign(self.time_left, env_ids, float("inf"))

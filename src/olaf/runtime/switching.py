"""Switching between the standing and the walking policy without a jump in the targets.

Both policies live in the same path frame, which simply carries over at a switch (walking
integrates the commanded path velocity from wherever standing left it; standing converges from
wherever walking left it). What could jump is the reference x_t = f(p_PF, g, phi), because the
two generators are different functions. So a switch happens only where they agree:

- ``plan_switch`` finds, once, the gait phases phi* of the zero-velocity walk cycle at which its
  pose is closest to a standing pose (the middle of each double support), and the standing
  command (torso roll, pitch, yaw relative to the path frame, torso height) that matches it.
- Stand -> walk: the posture command is steered to the matched posture (rate-limited); when it
  is there, walking starts at phi* with zero path velocity, which then ramps up.
- Walk -> stand: the path velocity command ramps to zero; standing starts when the phase passes
  a phi*, with the matched posture, which then ramps to the animated one.

All commands pass through ``RateLimiter``, so g_t itself never jumps either, and the PD targets
of the outgoing and incoming policies are cross-faded over a few ticks (``blend_s``) to absorb
any difference between two learned policies' outputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from olaf.kinds import COMMAND_NAMES, Walk

POSTURE_SLICE = slice(3, 7)  # standing g: torso roll, pitch, yaw, height
VELOCITY_SLICE = Walk.velocity  # walking g: vx, vy, yaw rate


def rpy_of_quat(q: torch.Tensor) -> torch.Tensor:
    """Roll, pitch, yaw (N, 3) of q = qz(yaw) qy(pitch) qx(roll) (the stand grid's convention)."""
    w, x, y, z = q.unbind(-1)
    roll = torch.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = torch.asin((2 * (w * y - z * x)).clamp(-1, 1))
    yaw = torch.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return torch.stack((roll, pitch, yaw), -1)


@dataclass(frozen=True)
class SwitchPlan:
    phases: tuple[float, ...]  # phi* in [0, 1): where walking and standing meet
    posture: np.ndarray  # (4,) the matching standing posture (roll, pitch, yaw, height)
    joint_gap: float  # max |q_walk(phi*) - q_stand(posture)| over the backbone joints (rad)
    tolerance: float = 0.005  # posture command within this (rad, m) of ``posture``: switch


def _stand_command(posture: torch.Tensor, neck: torch.Tensor) -> torch.Tensor:
    return torch.cat((neck, posture), dim=-1)


def plan_switch(walk_gen, stand_gen, n_phase: int = 200) -> SwitchPlan:
    """The phases of the zero-velocity walk whose pose a standing pose matches best."""
    phase = torch.arange(n_phase, dtype=torch.float32) / n_phase
    frame = torch.zeros(n_phase, 3)
    g_walk = torch.zeros(n_phase, len(COMMAND_NAMES["walk"]))
    walk = walk_gen(frame, g_walk, phase)
    both_down = (walk.contact > 0.5).all(dim=1)
    posture = torch.cat((rpy_of_quat(walk.torso_quat), walk.torso_pos[:, 2:3]), dim=1)
    stand = stand_gen(frame, _stand_command(posture, torch.zeros(n_phase, 3)))
    gap = (walk.joint_pos - stand.joint_pos).abs().max(dim=1).values
    gap = torch.where(both_down, gap, torch.inf)
    # one phi* per double support: the best phase in each half of the cycle
    best = []
    for half in (phase < 0.5, phase >= 0.5):
        i = int(torch.argmin(torch.where(half, gap, torch.inf)))
        if torch.isfinite(gap[i]):
            best.append(i)
    if not best:
        raise ValueError("the walk cycle has no double support to switch in")
    mean_posture = posture[best].mean(dim=0)
    mean_posture[0] = 0.0  # the two supports roll by +-r: stand upright, a half-way between
    stand_mean = stand_gen(frame[:1], _stand_command(mean_posture[None], torch.zeros(1, 3)))
    gap_mean = max(float((walk.joint_pos[i] - stand_mean.joint_pos[0]).abs().max()) for i in best)
    return SwitchPlan(
        phases=tuple(float(phase[i]) for i in best),
        posture=mean_posture.double().numpy(),
        joint_gap=gap_mean,
    )


def crossed(phase_prev: float, phase_new: float, targets) -> float | None:
    """The target phase passed when the phase moved from phase_prev to phase_new (wrapping)."""
    d_new = (phase_new - phase_prev) % 1.0
    for t in targets:
        if 0.0 < (t - phase_prev) % 1.0 <= d_new:
            return t
    return None


class RateLimiter:
    """y <- y + clip(x - y, -rate dt, rate dt): a command that moves, never jumps."""

    def __init__(self, rates: np.ndarray, dt: float, value: np.ndarray):
        self.rates = np.asarray(rates, dtype=float)
        self.dt = float(dt)
        self.value = np.asarray(value, dtype=float).copy()

    def step(self, target: np.ndarray) -> np.ndarray:
        step = self.rates * self.dt
        self.value = self.value + np.clip(np.asarray(target) - self.value, -step, step)
        return self.value.copy()

    def reset(self, value: np.ndarray) -> None:
        self.value = np.asarray(value, dtype=float).copy()


# Rates of change of g (per second): neck 3 rad/s (a quick glance), torso 0.6 rad/s and
# 0.1 m/s, path velocity 0.8 m/s^2 and 2 rad/s^2 (a few steps to reach full speed).
COMMAND_RATES = {
    "neck_pitch": 3.0,
    "neck_yaw": 3.0,
    "neck_roll": 3.0,
    "torso_roll": 0.6,
    "torso_pitch": 0.6,
    "torso_yaw": 0.6,
    "torso_height": 0.1,
    "vx": 0.8,
    "vy": 0.8,
    "yaw_rate": 2.0,
}


def rates_for(kind: str) -> np.ndarray:
    return np.array([COMMAND_RATES[n] for n in COMMAND_NAMES[kind]])

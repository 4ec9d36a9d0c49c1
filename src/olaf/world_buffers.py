"""What the environment keeps per world besides the simulator: the action history, the external
wrenches, the randomization's choices (for the critic), and the joint groups' indices."""

from __future__ import annotations

import torch

from olaf import worlds as W
from olaf.robot import Robot


class ActionHistory:
    """a_t, a_{t-1}, a_{t-2} for the action-rate and action-acceleration terms.

    A world given a non-finite action (a NaN from a diverging policy) holds its last action
    instead, so that no NaN reaches the physics, the rewards or the observations, and is flagged
    ``invalid``: the ``diverged`` termination ends it with a reward of 0."""

    def __init__(self, n: int, dim: int, device):
        self.current = torch.zeros(n, dim, device=device)
        self.previous = torch.zeros_like(self.current)
        self.before_previous = torch.zeros_like(self.current)
        self.invalid = torch.zeros(n, dtype=torch.bool, device=device)

    def push(self, action: torch.Tensor) -> None:
        finite = torch.isfinite(action).all(dim=-1)
        self.invalid.copy_(~finite)
        self.before_previous.copy_(self.previous)
        self.previous.copy_(self.current)
        self.current.copy_(torch.where(finite[:, None], action, self.previous))

    def reset(self, env_ids, held: torch.Tensor | float = 0.0) -> None:
        """As if ``held`` (the action that gives the targets the actuators now hold) had been
        applied for the last three steps. ``env_ids``: indices or a bool mask (``olaf.worlds``)."""
        for a in (self.current, self.previous, self.before_previous):
            W.assign(a, env_ids, held)


class Wrenches:
    """External forces: a short push on the torso and small persistent disturbances."""

    def __init__(self, robot: Robot, n: int, device):
        names = ["torso", "head", "left_foot", "right_foot"]
        self.disturbance_bodies = torch.tensor(robot.body_ids(names), device=device)
        self.push = torch.zeros(n, 6, device=device)
        self.push_time_left = torch.zeros(n, device=device)
        self.disturbance = torch.zeros(n, len(self.disturbance_bodies), 6, device=device)

    def total(self, dt: float) -> torch.Tensor:
        """(N, bodies, 6) to apply during the next step; pushes expire after their duration."""
        w = self.disturbance.clone()
        w[:, 0] = self.torso_upcoming()
        self.push_time_left -= dt
        return w

    def torso_upcoming(self) -> torch.Tensor:
        """(N, 6) the torso's wrench during the next step (its push, zero once expired, on top
        of its disturbance): what ``total`` applies and the critic is told."""
        return self.disturbance[:, 0] + self.push * (self.push_time_left > 0).float()[:, None]

    def reset(self, env_ids) -> None:
        for x in (self.push, self.push_time_left, self.disturbance):
            W.assign(x, env_ids, 0.0)


class Privileged:
    """What randomization chose for each world (the critic may see it)."""

    def __init__(self, n: int, num_actions: int, device, friction: float):
        self.friction = torch.full((n,), friction, device=device)
        self.mass_com = torch.zeros(n, 5, device=device)
        self.actuator_scales = torch.ones(n, 3 * num_actions, device=device)


class JointIndex:
    """Where the legs and the neck sit inside the 15 backbone entries."""

    def __init__(self, robot: Robot, device):
        names = robot.groups["backbone"]
        self.legs = torch.tensor([names.index(j) for j in robot.groups["legs"]], device=device)
        self.neck = torch.tensor([names.index(j) for j in robot.groups["neck"]], device=device)

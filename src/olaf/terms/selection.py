"""Joint and body selection for terms: which joints or bodies a term acts on, by a parameter.

A term parameter annotated ``JointIds`` takes, in the task config, one of

- a group of the robot (``legs``, ``neck``, ``left_leg``, ``backbone``, ... : ``Robot.groups``),
- a list of joint names,
- a regular expression matched against the whole joint name (``"left_.*"``, ``".*_knee"``),

and receives the indices of those joints in the backbone's order (the order of actions,
``state.q`` and the reference), resolved once when the task is built. Only backbone joints (the
policy's) can be selected: the show joints are not simulated by the policy's terms.

A parameter annotated ``BodyIds`` takes a list of body names of the MJCF or a regular expression
over them (``".*_foot"``) and receives their MuJoCo body ids (the index into the simulator's
per-body views, ``sim.views.xpos`` and the like).
"""

from __future__ import annotations

import re
from typing import Annotated

import torch

from olaf.config import ConfigError

JOINT_SELECTION = "olaf.joint_selection"  # the markers the managers look for
BODY_SELECTION = "olaf.body_selection"
JointIds = Annotated[torch.Tensor, JOINT_SELECTION]
BodyIds = Annotated[torch.Tensor, BODY_SELECTION]


def joint_names(robot, selection: str | list[str] | tuple[str, ...], where: str) -> list[str]:
    """The backbone joints a selection names, in backbone order."""
    backbone = list(robot.groups["backbone"])
    if isinstance(selection, str):
        if selection in robot.groups:
            chosen = set(robot.groups[selection])
        else:
            try:
                pattern = re.compile(selection)
            except re.error as e:
                raise ConfigError(
                    f"{where}: {selection!r} is not a group or a pattern ({e})"
                ) from None
            chosen = {j for j in backbone if pattern.fullmatch(j)}
    elif isinstance(selection, (list, tuple)) and all(isinstance(j, str) for j in selection):
        unknown = [j for j in selection if j not in backbone]
        if unknown:
            raise ConfigError(
                f"{where}: unknown backbone joint(s) {unknown}; joints: {', '.join(backbone)}"
            )
        chosen = set(selection)
    else:
        raise ConfigError(
            f"{where}: expected a group name, a list of joint names or a pattern, got {selection!r}"
        )
    names = [j for j in backbone if j in chosen]
    if not names:
        groups = ", ".join(g for g in robot.groups if set(robot.groups[g]) <= set(backbone))
        raise ConfigError(
            f"{where}: {selection!r} selects no backbone joint (groups: {groups}; or joint "
            "names, or a pattern over them)"
        )
    return names


def select_joints(robot, selection, device, where: str) -> torch.Tensor:
    """The backbone indices of a selection (a long tensor on ``device``)."""
    backbone = list(robot.groups["backbone"])
    names = joint_names(robot, selection, where)
    return torch.tensor([backbone.index(j) for j in names], dtype=torch.long, device=device)


def body_names(robot, selection: str | list[str] | tuple[str, ...], where: str) -> list[str]:
    """The bodies a selection names, in the model's order."""
    model = robot.model
    names = [model.body(i).name for i in range(model.nbody)]
    if isinstance(selection, str):
        try:
            pattern = re.compile(selection)
        except re.error as e:
            raise ConfigError(
                f"{where}: {selection!r} is not a body name or a pattern ({e})"
            ) from None
        chosen = [b for b in names if pattern.fullmatch(b)]
    elif isinstance(selection, (list, tuple)) and all(isinstance(b, str) for b in selection):
        unknown = [b for b in selection if b not in names]
        if unknown:
            raise ConfigError(f"{where}: unknown body(ies) {unknown}; bodies: {', '.join(names)}")
        chosen = [b for b in names if b in selection]
    else:
        raise ConfigError(f"{where}: expected a list of body names or a pattern, got {selection!r}")
    if not chosen:
        raise ConfigError(f"{where}: {selection!r} selects no body; bodies: {', '.join(names)}")
    return chosen


def select_bodies(robot, selection, device, where: str) -> torch.Tensor:
    """The MuJoCo body ids of a selection (a long tensor on ``device``)."""
    ids = [robot.model.body(b).id for b in body_names(robot, selection, where)]
    return torch.tensor(ids, dtype=torch.long, device=device)

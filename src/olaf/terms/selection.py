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


def pick_names(
    candidates: list[str], selection, where: str, what: str, groups: dict | None = None
) -> list[str]:
    """The ``candidates`` a selection names, in their order: a group of ``groups``, a list of
    names, or a regular expression matched against whole names. ``what``: the plural in the
    error messages ("backbone joints", "bodies")."""
    if isinstance(selection, str):
        if groups is not None and selection in groups:
            chosen = set(groups[selection])
        else:
            try:
                pattern = re.compile(selection)
            except re.error as e:
                kinds = "a group or a pattern" if groups is not None else "a name or a pattern"
                raise ConfigError(f"{where}: {selection!r} is not {kinds} ({e})") from None
            chosen = {c for c in candidates if pattern.fullmatch(c)}
    elif isinstance(selection, (list, tuple)) and all(isinstance(c, str) for c in selection):
        unknown = [c for c in selection if c not in candidates]
        if unknown:
            raise ConfigError(f"{where}: unknown {what} {unknown}; {what}: {', '.join(candidates)}")
        chosen = set(selection)
    else:
        forms = (
            "a group name, a list of names or a pattern"
            if groups
            else "a list of names or a pattern"
        )
        raise ConfigError(f"{where}: expected {forms}, got {selection!r}")
    names = [c for c in candidates if c in chosen]
    if not names:
        offered = f"groups: {', '.join(groups)}; " if groups else ""
        raise ConfigError(
            f"{where}: {selection!r} selects no {what} ({offered}or names, or a pattern over them)"
        )
    return names


def select_joints(robot, selection, device, where: str) -> torch.Tensor:
    """The backbone indices of a selection (a long tensor on ``device``)."""
    backbone = list(robot.groups["backbone"])
    within = {g: j for g, j in robot.groups.items() if set(j) <= set(backbone)}
    names = pick_names(backbone, selection, where, "backbone joints", within)
    return torch.tensor([backbone.index(j) for j in names], dtype=torch.long, device=device)


def select_bodies(robot, selection, device, where: str) -> torch.Tensor:
    """The MuJoCo body ids of a selection (a long tensor on ``device``)."""
    model = robot.model
    names = pick_names([model.body(i).name for i in range(model.nbody)], selection, where, "bodies")
    return torch.tensor([model.body(b).id for b in names], dtype=torch.long, device=device)

"""Stored task configs from older code, brought to the current schema (``TASK_CONFIG_VERSION``).

A checkpoint stores its task config whole (``olaf.rl.checkpoint``), so a run resumes and a policy
evaluates on the task it was trained on, not on today's YAML. When the schema changes, the
change is written here as one step from a version to the next, applied before the stored dict is
read; the schema's defaults stay equal to the shipped YAML (``envs/common.yaml``) instead of
being frozen at what an old run needs. A config without ``version`` is version 1.
"""

from __future__ import annotations

import copy
from collections.abc import Callable

TASK_CONFIG_VERSION = 2

# version 1 -> 2: the per-group copies of the joint terms became one term with a joint
# selection (olaf.terms.selection); the entries keep their names and weights.
_JOINT_TERMS_V2 = {
    "rewards": {
        "leg_joint_position": ("joint_position", "legs"),
        "neck_joint_position": ("joint_position", "neck"),
        "leg_joint_velocity": ("joint_velocity", "legs"),
        "neck_joint_velocity": ("joint_velocity", "neck"),
        "leg_action_rate": ("action_rate", "legs"),
        "neck_action_rate": ("action_rate", "neck"),
        "leg_action_acceleration": ("action_acceleration", "legs"),
        "neck_action_acceleration": ("action_acceleration", "neck"),
        "neck_temperature": ("temperature_barrier", "neck"),
    },
    "observations": {"neck_temperature": ("temperature", "neck")},
}


def _select_joints(entry: dict, func: str, joints: str) -> None:
    if not entry.get("func"):  # a term named by its entry: the v1 function of that name
        entry["func"] = func
        entry["params"] = {"joints": joints, **(entry.get("params") or {})}


def _v1_to_v2(cfg: dict) -> None:
    for name, (func, joints) in _JOINT_TERMS_V2["rewards"].items():
        if isinstance(cfg.get("rewards", {}).get(name), dict):
            _select_joints(cfg["rewards"][name], func, joints)
    for group in (cfg.get("observations") or {}).values():
        for name, (func, joints) in _JOINT_TERMS_V2["observations"].items():
            terms = group.get("terms") or {}
            if isinstance(terms.get(name), dict):
                _select_joints(terms[name], func, joints)
    # keys whose absence meant the behaviour before they existed (defaults now follow the YAML)
    cfg.setdefault("only_positive_rewards", False)
    cfg.setdefault("commands", {}).setdefault("smoothing_s", 0.0)


MIGRATIONS: dict[int, Callable[[dict], None]] = {1: _v1_to_v2}


def migrate_task_config(stored: dict) -> dict:
    """A stored task config (a plain dict) as the current schema reads it: each step from its
    version up, applied to a copy. A config from newer code than this is refused."""
    cfg = copy.deepcopy(dict(stored))
    version = int(cfg.get("version", 1))
    if version > TASK_CONFIG_VERSION:
        raise ValueError(
            f"task config version {version} is newer than this code's {TASK_CONFIG_VERSION}: "
            "update olaf-rl"
        )
    while version < TASK_CONFIG_VERSION:
        MIGRATIONS[version](cfg)
        version += 1
    cfg["version"] = TASK_CONFIG_VERSION
    return cfg

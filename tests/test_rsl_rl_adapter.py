"""rsl-rl beyond its public API is used in one module (olaf.rl.runner), name by name: an
rsl-rl release that moves one of those names fails here, naming it, not somewhere in training."""

import inspect
import re

from rsl_rl.runners import OnPolicyRunner
from rsl_rl.utils.logger import Logger

from olaf.rl import runner as adapter

CLASSES = {"OnPolicyRunner": OnPolicyRunner, "Logger": Logger}


def _has(cls: type, name: str) -> bool:
    """A method or class attribute, or an attribute its constructor (or a method) assigns."""
    if hasattr(cls, name):
        return True
    source = inspect.getsource(cls)
    return re.search(rf"self\.{name}\s*(:[^=\n]+)?=", source) is not None


def test_every_rsl_rl_internal_the_adapter_uses_is_still_there():
    moved = [f"{c}.{n} ({why})" for (c, n), why in adapter.RSL_RL_INTERNALS.items()
             if not _has(CLASSES[c], n)]  # fmt: skip
    assert not moved, "rsl-rl moved what olaf.rl.runner relies on: " + "; ".join(moved)


def test_the_check_sees_a_missing_name():
    assert not _has(Logger, "no_such_buffer") and _has(Logger, "step_buffers")


def test_the_logger_hooks_keep_their_signatures():
    """OlafLogger calls Logger.log and Logger.__init__ with these parameters."""
    log = inspect.signature(Logger.log).parameters
    assert list(log)[:8] == [
        "self", "it", "start_it", "total_it", "collect_time", "learn_time", "loss_dict",
        "stats_dict",
    ]  # fmt: skip
    init = set(inspect.signature(Logger.__init__).parameters)
    assert {"log_dir", "cfg", "env_cfg", "num_envs", "is_distributed", "gpu_world_size",
            "gpu_global_rank", "device"} <= init  # fmt: skip


def test_no_other_module_reaches_into_rsl_rl_internals():
    """Outside the adapter, olaf uses rsl-rl's public names only (no ``._name`` of its)."""
    from pathlib import Path

    src = Path(adapter.__file__).parents[1]
    offenders = []
    for path in src.rglob("*.py"):
        if path.name == "runner.py" and path.parent.name == "rl":
            continue
        text = path.read_text()
        if "rsl_rl" in text:
            for m in re.finditer(r"\b(runner|alg|logger|policy|actor|critic)\._[a-z]\w*", text):
                offenders.append(f"{path.relative_to(src)}: {m.group(0)}")
    assert not offenders, offenders

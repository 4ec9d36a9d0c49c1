"""One source for every setting: the schema's defaults are the shipped YAML's, and a task config
stored by older code comes back through an explicit migration keyed by its version."""

import pytest
import torch
from conftest import trained_run

from olaf.config import ConfigError, from_dict, load_yaml, to_dict
from olaf.paths import ENVS_DIR
from olaf.rl.checkpoint import load_checkpoint, newest_checkpoint, task_config
from olaf.rl.train import resolve_configs
from olaf.task_migration import TASK_CONFIG_VERSION, migrate_task_config
from olaf.tasks import TaskCfg, load_task, stored_task

TERM_TABLES = ("observations", "rewards", "terminations", "events")


def _leaves(tree: dict, path: str = ""):
    for key, value in tree.items():
        if isinstance(value, dict):
            yield from _leaves(value, f"{path}{key}.")
        else:
            yield f"{path}{key}", value


def test_the_schema_defaults_are_the_shipped_common_settings():
    """Every setting envs/common.yaml gives (outside the term tables, which have no schema
    default) is the schema's default too: no default frozen at an old behaviour."""
    common = {k: v for k, v in load_yaml(ENVS_DIR / "common.yaml").items() if k not in TERM_TABLES}
    defaults = dict(_leaves(to_dict(TaskCfg())))
    for key, value in _leaves(common):
        got = defaults[key]
        assert (list(got) if isinstance(got, tuple) else got) == value, key


def _as_version_1(cfg: TaskCfg) -> dict:
    """A config as the code before the joint selections stored it."""
    d = to_dict(cfg)
    del d["version"]
    del d["commands"]["smoothing_s"]  # a key that version did not have
    for entry in d["rewards"].values():
        if entry["func"] in ("joint_position", "joint_velocity", "action_rate",
                             "action_acceleration", "temperature_barrier"):  # fmt: skip
            entry["func"] = ""
            entry["params"].pop("joints")
    for group in d["observations"].values():
        entry = group["terms"]["neck_temperature"]
        entry["func"], entry["params"] = "", {}
    return d


@pytest.mark.parametrize("task", ["olaf_stand", "olaf_walk"])
def test_a_version_1_config_comes_back_as_the_task_it_was_trained_on(task):
    today = load_task(task)
    old = stored_task(_as_version_1(today))
    assert old.version == TASK_CONFIG_VERSION
    # the same terms, selections and weights; the key it lacked keeps the behaviour of its time
    assert old.rewards == today.rewards and old.observations == today.observations
    assert old.commands.smoothing_s == 0.0 and today.commands.smoothing_s == 0.25
    migrated = migrate_task_config(_as_version_1(today))
    assert migrated["rewards"]["leg_action_rate"]["params"] == {"joints": "legs"}


def test_a_config_from_newer_code_is_refused_in_one_line():
    newer = {**to_dict(load_task("olaf_stand")), "version": TASK_CONFIG_VERSION + 1}
    with pytest.raises(ConfigError, match="version 3 is newer than this code's 2"):
        stored_task(newer)


def test_the_shipped_policies_stored_before_the_version_key_still_load():
    _, data = load_checkpoint("olaf_walk")
    assert "version" not in data["infos"]["config"]["task"]  # written by version 1 code
    cfg = task_config(data, [])
    assert cfg.rewards["neck_joint_position"].params == {"joints": "neck"}
    assert cfg.commands.smoothing_s == data["infos"]["config"]["task"]["commands"]["smoothing_s"]


def test_a_run_saved_by_version_1_code_resumes_on_the_task_it_was_trained_on(
    tmp_path_factory, tmp_path
):
    run_dir, _ = trained_run(tmp_path_factory, "olaf_stand")
    data = torch.load(newest_checkpoint(run_dir), map_location="cpu", weights_only=False)
    today = from_dict(TaskCfg, data["infos"]["config"]["task"])
    data["infos"]["config"]["task"] = _as_version_1(today)
    torch.save(data, tmp_path / "model_2.pt")
    task, _, _ = resolve_configs([f"resume={tmp_path}"])
    assert task.rewards == today.rewards and task.observations == today.observations
    assert task.commands.smoothing_s == 0.0  # the key version 1 lacked: g_t jumped then

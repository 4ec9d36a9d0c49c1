"""Config machinery: YAML round trip, `_include_` composition, strict typing, CLI overrides.

The sample dataclasses mirror the shape of the real task configs (a task with a simulator section,
reward and observation term tables name -> term config) without depending on them.
"""

from __future__ import annotations  # string annotations: from_dict must resolve them

import dataclasses
from dataclasses import dataclass, field
from typing import Literal, Optional

import pytest

from olaf.config import (
    ConfigError,
    apply_overrides,
    deep_merge,
    from_dict,
    load_config,
    load_yaml,
    parse_cli,
    parse_override,
    save_yaml,
    to_dict,
)


@dataclass
class SimCfg:
    dt: float = 1 / 600
    substeps: int = 12
    device: str = "cpu"
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)


@dataclass
class RewardTermCfg:
    weight: float
    params: dict = field(default_factory=dict, metadata={"open": True})


@dataclass
class ObsTermCfg:
    func: str
    noise: float | None = None
    scale: Optional[float] = None  # noqa: UP045 (the typing spelling must work too)
    history: int = 1


@dataclass
class TaskCfg:
    name: str
    episode_length_s: float = 20.0
    mode: Literal["walk", "stand"] = "walk"
    sim: SimCfg = field(default_factory=SimCfg)
    rewards: dict[str, RewardTermCfg] = field(default_factory=dict)
    observations: dict[str, ObsTermCfg] = field(default_factory=dict, metadata={"open": True})
    joint_names: list[str] = field(default_factory=list)
    kp: tuple[float, ...] = ()
    action_scale: float | list[float] = 0.25
    command_ranges: dict[str, tuple[float, float]] = field(default_factory=dict)
    seed: int | None = None
    debug: bool = False


@dataclass
class ThermalCfg:
    T_max: float = 80.0
    T_clip: float = 85.0

    def __post_init__(self):
        if self.T_clip < self.T_max:
            raise ValueError(f"T_clip ({self.T_clip}) must be >= T_max ({self.T_max})")


def walk_task() -> TaskCfg:
    return TaskCfg(
        name="olaf_walk",
        episode_length_s=20.0,
        sim=SimCfg(dt=1 / 600, substeps=12, device="1e-3", gravity=(0.0, 0.0, -9.81)),
        rewards={
            "torso_pos_xy": RewardTermCfg(1.0, {"std": 0.05}),
            "neck_temperature": RewardTermCfg(2.5e-5, {"gamma_T": 0.312, "T_max": 80.0}),
            "foot_impact": RewardTermCfg(-0.5, {"feet": ["left_foot", "right_foot"]}),
        },
        observations={"joint_pos": ObsTermCfg("joint_pos", noise=0.01), "phase": ObsTermCfg("phi")},
        joint_names=["left_hip_yaw", "left_hip_roll"],
        kp=(20.0, 25.5),
        action_scale=[0.25, 0.5],
        command_ranges={"vx": (-0.2, 0.4)},
        seed=None,
        debug=True,
    )


def message(excinfo) -> str:
    text = str(excinfo.value)
    assert "\n" not in text, "config errors are one line"
    return text


# ----------------------------------------------------------------------------- round trip


def test_save_then_load_gives_an_equal_config(tmp_path):
    cfg = walk_task()
    save_yaml(cfg, tmp_path / "sub" / "task.yaml")
    back = from_dict(TaskCfg, load_yaml(tmp_path / "sub" / "task.yaml"))
    assert back == cfg
    assert isinstance(back.kp, tuple) and isinstance(back.sim.gravity, tuple)
    assert back.sim.device == "1e-3"  # a float-looking *string* stays a string
    assert isinstance(back.rewards["neck_temperature"], RewardTermCfg)


def test_to_dict_is_plain_yaml_data():
    data = to_dict(walk_task())
    assert data["kp"] == [20.0, 25.5] and data["sim"]["gravity"] == [0.0, 0.0, -9.81]
    assert data["rewards"]["foot_impact"] == {
        "weight": -0.5,
        "params": {"feet": ["left_foot", "right_foot"]},
    }
    assert from_dict(TaskCfg, data) == walk_task()


# ----------------------------------------------------------------------------- from_dict typing


def test_from_dict_builds_nested_dataclasses_and_converts_types():
    cfg = from_dict(
        TaskCfg,
        {
            "name": "t",
            "episode_length_s": 10,  # int where a float is expected: fine, becomes float
            "sim": {"dt": 0.002, "gravity": [0, 0, -9.81]},
            "rewards": {"alive": {"weight": 1}},
            "observations": {"q": {"func": "joint_pos", "scale": 2}},
            "kp": [1, 2, 3],
            "action_scale": 0.5,
            "mode": "stand",
            "seed": 3,
        },
    )
    assert cfg.episode_length_s == 10.0 and type(cfg.episode_length_s) is float
    assert cfg.sim == SimCfg(dt=0.002, gravity=(0.0, 0.0, -9.81))
    assert cfg.sim.substeps == 12  # default kept
    assert cfg.rewards == {"alive": RewardTermCfg(weight=1.0)}
    assert cfg.observations["q"].scale == 2.0 and cfg.observations["q"].noise is None
    assert cfg.kp == (1.0, 2.0, 3.0) and cfg.mode == "stand" and cfg.seed == 3


@pytest.mark.parametrize(
    "data, expected",
    [
        ({"sim": {"dtt": 0.1}}, "unknown key 'sim.dtt' (did you mean: dt?)"),
        (
            {"rewards": {"a": {"weight": 1, "parms": {}}}},
            "unknown key 'rewards.a.parms' (did you mean: params?)",
        ),
        ({"zzz": 1}, "unknown key 'zzz' (valid keys: action_scale, command_ranges, debug,"),
        ({"sim": {"dt": "fast"}}, "'sim.dt' expects float, got 'fast' (str)"),
        ({"sim": {"substeps": 12.0}}, "'sim.substeps' expects int, got 12.0 (float)"),
        ({"sim": {"substeps": True}}, "'sim.substeps' expects int, got True (bool)"),
        ({"debug": 1}, "'debug' expects bool, got 1 (int)"),
        ({"sim": 3}, "'sim' expects SimCfg, got 3 (int)"),
        ({"sim": {"gravity": [0, -9.81]}}, "'sim.gravity' expects tuple[float, float, float]"),
        ({"joint_names": ["a", 2]}, "'joint_names[1]' expects str, got 2 (int)"),
        ({"kp": [1.0, "x"]}, "'kp[1]' expects float, got 'x' (str)"),
        ({"seed": 1.5}, "'seed' expects int, got 1.5 (float)"),
        ({"action_scale": "big"}, "'action_scale' expects float | list[float], got 'big' (str)"),
        ({"command_ranges": {"vx": [0, "a"]}}, "'command_ranges.vx[1]' expects float"),
        ({"rewards": {"a": 1.0}}, "'rewards.a' expects RewardTermCfg, got 1.0 (float)"),
        ({"rewards": {"a": {"params": {}}}}, "missing required key 'rewards.a.weight' (float)"),
        ({"mode": "wlak"}, "'mode' expects Literal['walk', 'stand'], got 'wlak' (str)"),
        ({"observations": {"q": {"func": "f", "noise": "x"}}}, "'observations.q.noise' expects"),
    ],
)
def test_from_dict_errors_name_the_dotted_key(data, expected):
    with pytest.raises(ConfigError) as e:
        from_dict(TaskCfg, {"name": "t", **data})
    assert message(e).startswith(expected)


def test_literal_error_suggests_the_closest_choice():
    with pytest.raises(ConfigError) as e:
        from_dict(TaskCfg, {"name": "t", "mode": "wlak"})
    assert message(e).endswith("(did you mean: walk?)")


def test_missing_top_level_key_is_named():
    with pytest.raises(ConfigError) as e:
        from_dict(TaskCfg, {"episode_length_s": 3.0})
    assert message(e) == "missing required key 'name' (str)"


def test_post_init_check_becomes_a_config_error_with_its_location():
    assert from_dict(ThermalCfg, {"T_max": 70}) == ThermalCfg(70.0, 85.0)
    with pytest.raises(ConfigError) as e:
        from_dict(ThermalCfg, {"T_clip": 75}, path="thermal")
    assert message(e) == "'thermal': T_clip (75.0) must be >= T_max (80.0)"


def test_config_error_is_a_value_error():
    assert issubclass(ConfigError, ValueError)


# ----------------------------------------------------------------------------- YAML includes


def write(path, text):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_includes_merge_first_then_local_keys_override(tmp_path):
    write(tmp_path / "base.yaml", "sim: {dt: 0.002, substeps: 10}\nepisode_length_s: 20\nname: b\n")
    write(tmp_path / "rewards" / "common.yaml", "alive: {weight: 1.0}\n")
    write(
        tmp_path / "rewards" / "walk.yaml",  # nested include: relative to *this* file
        "_include_: common.yaml\n"
        "torso_pos_xy: {weight: 1.0, params: {std: 0.05, axis: [0, 1]}}\n"
        "neck_temperature: {weight: 1.0e-3}\n",
    )
    write(tmp_path / "longer.yaml", "episode_length_s: 30\n")
    task = write(
        tmp_path / "envs" / "walk.yaml",
        "_include_: [../base.yaml, ../longer.yaml]\n"  # later includes win
        "name: olaf_walk\n"
        "sim: {substeps: 12}\n"  # nested mapping merges: dt kept
        "rewards:\n"
        "  _include_: ../rewards/walk.yaml\n"  # an include inside a sub-mapping
        "  torso_pos_xy: {params: {std: 0.1}}\n"
        "  neck_temperature: {weight: 2e-5}\n",
    )
    data = load_yaml(task)
    assert data == {
        "sim": {"dt": 0.002, "substeps": 12},
        "episode_length_s": 30,
        "name": "olaf_walk",
        "rewards": {
            "alive": {"weight": 1.0},
            "torso_pos_xy": {"weight": 1.0, "params": {"std": 0.1, "axis": [0, 1]}},
            "neck_temperature": {"weight": 2e-5},  # 2e-5 is a float, not YAML 1.1's string
        },
    }
    cfg = load_config(TaskCfg, task, ["rewards.alive.weight=0"])
    assert cfg.rewards["alive"].weight == 0.0 and cfg.sim.dt == 0.002


def test_a_diamond_include_is_not_a_cycle(tmp_path):
    write(tmp_path / "common.yaml", "x: 1\n")
    write(tmp_path / "a.yaml", "_include_: common.yaml\ny: 2\n")
    write(tmp_path / "b.yaml", "_include_: common.yaml\nz: 3\n")
    top = write(tmp_path / "top.yaml", "_include_: [a.yaml, b.yaml]\n")
    assert load_yaml(top) == {"x": 1, "y": 2, "z": 3}


def test_include_cycle_fails_clearly(tmp_path):
    write(tmp_path / "a.yaml", "_include_: b.yaml\n")
    write(tmp_path / "b.yaml", "sim: {_include_: a.yaml}\n")
    with pytest.raises(ConfigError) as e:
        load_yaml(tmp_path / "a.yaml")
    assert message(e) == "include cycle: a.yaml -> b.yaml -> a.yaml"
    write(tmp_path / "self.yaml", "_include_: self.yaml\n")
    with pytest.raises(ConfigError, match="include cycle: self.yaml -> self.yaml"):
        load_yaml(tmp_path / "self.yaml")


def test_file_problems_are_config_errors(tmp_path):
    write(tmp_path / "a.yaml", "_include_: missing.yaml\n")
    with pytest.raises(ConfigError) as e:
        load_yaml(tmp_path / "a.yaml")
    assert "missing.yaml" in message(e) and "included from" in message(e)
    write(tmp_path / "bad.yaml", "sim:\n  dt: [1, 2\n")
    with pytest.raises(ConfigError) as e:
        load_yaml(tmp_path / "bad.yaml")
    assert "invalid YAML at line" in message(e)
    write(tmp_path / "list.yaml", "- 1\n- 2\n")
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        load_yaml(tmp_path / "list.yaml")
    write(tmp_path / "inc.yaml", "_include_: 3\n")
    with pytest.raises(ConfigError, match="_include_ must be a path or a list of paths"):
        load_yaml(tmp_path / "inc.yaml")
    assert load_yaml(write(tmp_path / "empty.yaml", "")) == {}


def test_load_config_names_the_file_in_schema_errors(tmp_path):
    path = write(tmp_path / "t.yaml", "name: t\nrewards: {torso_pos_xy: {wieght: 1}}\n")
    with pytest.raises(ConfigError) as e:
        load_config(TaskCfg, path)
    expected = "unknown key 'rewards.torso_pos_xy.wieght' (did you mean: weight?)"
    assert message(e) == f"{path}: {expected}"


def test_deep_merge_does_not_mutate_its_inputs():
    base = {"a": {"b": 1, "c": 2}, "l": [1, 2]}
    out = deep_merge(base, {"a": {"b": 5}, "l": [3]})
    assert out == {"a": {"b": 5, "c": 2}, "l": [3]}  # lists replace, mappings merge
    assert base == {"a": {"b": 1, "c": 2}, "l": [1, 2]}


# ----------------------------------------------------------------------------- overrides


def test_overrides_parse_yaml_values_and_return_a_new_config():
    cfg = walk_task()
    new = apply_overrides(
        cfg,
        [
            "sim.dt=1e-3",
            "episode_length_s=10",
            "debug=false",
            "joint_names=[neck_pitch, neck_yaw]",
            "seed=7",
            "mode=stand",
            "kp=[1, 2, 3]",
            "command_ranges.vx=[-0.5, 0.5]",
            "sim.device=cuda:0",
        ],
    )
    assert new.sim.dt == 1e-3 and type(new.sim.dt) is float
    assert new.episode_length_s == 10.0 and type(new.episode_length_s) is float
    assert new.debug is False and new.seed == 7 and new.mode == "stand"
    assert new.joint_names == ["neck_pitch", "neck_yaw"] and new.kp == (1.0, 2.0, 3.0)
    assert new.command_ranges == {"vx": (-0.5, 0.5)} and new.sim.device == "cuda:0"
    assert cfg == walk_task(), "the input config is not modified"
    assert apply_overrides(new, ["seed=null"]).seed is None
    assert apply_overrides(cfg, []) == cfg


def test_setting_a_reward_weight_to_zero_is_one_override():
    cfg = apply_overrides(walk_task(), ["rewards.neck_temperature.weight=0"])
    assert cfg.rewards["neck_temperature"] == RewardTermCfg(0.0, {"gamma_T": 0.312, "T_max": 80.0})
    assert cfg.rewards["torso_pos_xy"] == walk_task().rewards["torso_pos_xy"]


def test_override_reaches_into_term_params():
    cfg = apply_overrides(
        walk_task(),
        ["rewards.neck_temperature.params.gamma_T=0.5", "rewards.torso_pos_xy.params.new=1"],
    )
    assert cfg.rewards["neck_temperature"].params == {"gamma_T": 0.5, "T_max": 80.0}
    assert cfg.rewards["torso_pos_xy"].params == {"std": 0.05, "new": 1}  # params is open


def test_mapping_override_merges_into_the_subtree_and_is_checked():
    cfg = apply_overrides(walk_task(), ["sim={dt: 0.01, substeps: 4}"])
    assert cfg.sim == SimCfg(dt=0.01, substeps=4, device="1e-3")  # unnamed keys kept
    cfg = apply_overrides(walk_task(), ["rewards={torso_pos_xy: {weight: 3}}"])
    assert cfg.rewards["torso_pos_xy"] == RewardTermCfg(3.0, {"std": 0.05})
    assert len(cfg.rewards) == 3
    with pytest.raises(ConfigError) as e:
        apply_overrides(walk_task(), ["sim={dtt: 0.01}"])
    assert message(e) == "unknown key 'sim.dtt' (did you mean: dt?)"
    with pytest.raises(ConfigError) as e:
        apply_overrides(walk_task(), ["sim={dt: fast}"])
    assert message(e) == "'sim.dt' expects float, got 'fast' (str)"
    with pytest.raises(ConfigError) as e:
        apply_overrides(walk_task(), ["rewards={torso_pos_xx: {weight: 1}}"])
    assert message(e) == "unknown key 'rewards.torso_pos_xx' (did you mean: torso_pos_xy?)"


def test_closed_term_table_rejects_new_entries_with_closest_match():
    with pytest.raises(ConfigError) as e:
        apply_overrides(walk_task(), ["rewards.torso_pos_xx.weight=1"])
    assert message(e) == "unknown key 'rewards.torso_pos_xx' (did you mean: torso_pos_xy?)"
    with pytest.raises(ConfigError) as e:
        apply_overrides(walk_task(), ["rewards.zzz=1"])
    assert message(e).startswith("unknown key 'rewards.zzz' (valid keys: foot_impact, ")
    with pytest.raises(ConfigError) as e:
        apply_overrides(walk_task(), ["command_ranges.vy=[0, 1]"])
    assert message(e) == "unknown key 'command_ranges.vy' (valid keys: vx)"


def test_open_term_table_accepts_new_entries_but_checks_them():
    cfg = apply_overrides(walk_task(), ["observations.base_lin_vel={func: lin_vel, noise: 0.1}"])
    assert cfg.observations["base_lin_vel"] == ObsTermCfg("lin_vel", noise=0.1)
    cfg = apply_overrides(walk_task(), ["observations.gyro.func=ang_vel"])
    assert cfg.observations["gyro"] == ObsTermCfg("ang_vel")
    with pytest.raises(ConfigError) as e:
        apply_overrides(walk_task(), ["observations.gyro.noise=0.1"])
    assert message(e) == "missing required key 'observations.gyro.func' (str)"
    with pytest.raises(ConfigError) as e:
        apply_overrides(walk_task(), ["observations.gyro={func: g, nosie: 1}"])
    assert message(e) == "unknown key 'observations.gyro.nosie' (did you mean: noise?)"


def test_field_metadata_marks_open_tables():
    fields = {f.name: f for f in dataclasses.fields(TaskCfg)}
    assert fields["observations"].metadata["open"] and "open" not in fields["rewards"].metadata


@pytest.mark.parametrize(
    "override, expected",
    [
        ("sim.dt=fast", "'sim.dt' expects float, got 'fast' (str)"),
        ("sim.substeps=1.5", "'sim.substeps' expects int, got 1.5 (float)"),
        ("debug=1", "'debug' expects bool, got 1 (int)"),
        ("mode=run", "'mode' expects Literal['walk', 'stand'], got 'run' (str)"),
        ("sim.dtt=1", "unknown key 'sim.dtt' (did you mean: dt?)"),
        ("simm.dt=1", "unknown key 'simm' (did you mean: sim?)"),
        ("sim.dt.x=1", "cannot set 'sim.dt.x': 'sim.dt' is float, not a section"),
        ("name=", "'name' expects str, got None (NoneType)"),
        ("sim.dt", "bad override 'sim.dt' (expected key=value, e.g. env.num_envs=64)"),
        ("=3", "bad override '=3'"),
        ("sim..dt=3", "bad override 'sim..dt=3'"),
        ("kp=[1, 2", "bad override 'kp=[1, 2': invalid YAML at line 1"),
    ],
)
def test_override_errors(override, expected):
    with pytest.raises(ConfigError) as e:
        apply_overrides(walk_task(), [override])
    assert message(e).startswith(expected)


def test_parse_override_value_is_yaml():
    assert parse_override("a.b=1e-3") == ("a.b", 0.001)
    assert parse_override("a=-2E+2") == ("a", -200.0)
    assert parse_override("a=true") == ("a", True)
    assert parse_override("a=[1, 2]") == ("a", [1, 2])
    assert parse_override("a=null") == ("a", None)
    assert parse_override("a={x: 1}") == ("a", {"x": 1})
    assert parse_override("a=x=y") == ("a", "x=y")  # only the first '=' splits
    assert parse_override("a=12") == ("a", 12)


def test_parse_cli_splits_overrides_from_other_arguments():
    argv = ["task=olaf_walk", "run.ckpt", "env.num_envs=64", "--rerun", "--device=cuda"]
    positional, overrides = parse_cli(argv)
    assert positional == ["run.ckpt", "--rerun", "--device=cuda"]
    assert overrides == ["task=olaf_walk", "env.num_envs=64"]
    assert parse_cli([]) == ([], [])

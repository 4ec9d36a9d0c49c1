"""A task kind is a class chosen by config: a new one runs without a change to the package."""

import pytest
import torch

from olaf.config import ConfigError
from olaf.env import make_env
from olaf.kinds import Stand, Walk, task_kind
from olaf.managers.command import nominal_command


class StillStand(Stand):
    """Standing with a fixed command: the neck ahead, the torso at its nominal pose."""

    name = "still_stand"

    def shape_commands(self, g, cfg):
        low = torch.tensor([cfg.ranges[n][0] for n in self.command_names], device=g.device)
        high = torch.tensor([cfg.ranges[n][1] for n in self.command_names], device=g.device)
        return nominal_command(low, high).expand_as(g).clone()


def test_the_papers_two_kinds_own_their_commands_and_phase():
    walk, stand = task_kind("walk"), task_kind("stand")
    assert walk.command_names[3:] == ("vx", "vy", "yaw_rate")
    assert stand.command_names[3:] == ("torso_roll", "torso_pitch", "torso_yaw", "torso_height")
    phase = torch.tensor([0.99])
    assert stand.next_phase(phase, 0.02, None) is phase  # standing has no gait phase
    gen = type("G", (), {"period": 1.0})()
    assert walk.next_phase(phase, 0.02, gen).item() == pytest.approx(0.01)


def test_a_kind_defined_in_a_test_file_runs_without_touching_src():
    env = make_env("olaf_stand", [f"kind={__name__}:StillStand"], num_envs=3, device="cpu")
    assert isinstance(env.task_kind, StillStand)
    fixed = env.commands.command[0].clone()
    for _ in range(30):  # commands resample every 3-8 s; reset worlds draw new ones
        env.step(torch.zeros(3, env.num_actions))
        env.commands.sample(torch.ones(3, dtype=torch.bool))  # a resample, by force
        env.commands.step(env.dt)
        assert torch.equal(env.commands.command, fixed.expand(3, -1))
    assert torch.isfinite(env.obs["policy"]).all()


def test_an_unknown_kind_is_one_line_naming_the_known_ones():
    with pytest.raises(ConfigError, match="unknown task kind 'crawl'; known: walk, stand"):
        make_env("olaf_stand", ["kind=crawl"], num_envs=1, device="cpu")
    with pytest.raises(ConfigError, match="has no 'nothing'"):
        make_env("olaf_stand", [f"kind={__name__}:nothing"], num_envs=1, device="cpu")
    assert isinstance(task_kind(f"{__name__}:StillStand"), Stand)
    assert not isinstance(task_kind("walk"), Stand) and isinstance(task_kind("walk"), Walk)

"""olaf.rl.ppo: a critic learning rate of its own beside rsl-rl's adaptive schedule of the actor's,
and runs resuming across the two optimizer layouts with Adam's moments kept."""

from __future__ import annotations

import shutil

import torch
from conftest import run, trained_run
from torch import nn

from olaf.rl.ppo import SplitRateAdam, regroup_optimizer_state


def one_step(opt, modules) -> None:
    opt.zero_grad()
    sum(m(torch.ones(1, 3)).sum() for m in modules).backward()
    opt.step()


def test_the_critic_keeps_its_rate_while_the_schedule_moves_the_actors():
    torch.manual_seed(0)
    actor, critic = nn.Linear(3, 2), nn.Linear(3, 1)
    opt = SplitRateAdam(actor.parameters(), critic.parameters(), lr=1e-3, critic_lr=1e-3)
    a0, c0 = actor.weight.detach().clone(), critic.weight.detach().clone()
    for group in opt.param_groups:  # what rsl-rl's schedule does before every step
        group["lr"] = 1e-5
    one_step(opt, (actor, critic))
    # Adam's first step moves every parameter by its group's rate
    assert torch.allclose((actor.weight - a0).abs(), torch.full_like(a0, 1e-5), rtol=1e-3)
    assert torch.allclose((critic.weight - c0).abs(), torch.full_like(c0, 1e-3), rtol=1e-3)
    assert opt.param_groups[0]["lr"] == 1e-5 and opt.param_groups[1]["lr"] == 1e-3


def test_a_shared_rate_adam_state_splits_into_actor_and_critic_with_its_moments():
    torch.manual_seed(0)
    actor, critic = nn.Linear(3, 2), nn.Linear(3, 1)
    shared = torch.optim.Adam([*actor.parameters(), *critic.parameters()], lr=1e-4)
    for _ in range(3):
        one_step(shared, (actor, critic))
    split = SplitRateAdam(actor.parameters(), critic.parameters(), lr=1e-3, critic_lr=1e-3)
    split.load_state_dict(regroup_optimizer_state(shared.state_dict(), n_actor=2))
    for p in [*actor.parameters(), *critic.parameters()]:
        assert torch.equal(split.state[p]["exp_avg"], shared.state[p]["exp_avg"])
        assert int(split.state[p]["step"]) == 3
    assert split.param_groups[0]["lr"] == 1e-4  # the actor's scheduled rate goes on
    # and back: one group again, the same moments
    merged = regroup_optimizer_state(split.state_dict(), n_actor=None)
    again = torch.optim.Adam([*actor.parameters(), *critic.parameters()], lr=1e-3)
    again.load_state_dict(merged)
    for p in critic.parameters():
        assert torch.equal(again.state[p]["exp_avg_sq"], shared.state[p]["exp_avg_sq"])


def test_a_run_resumes_with_the_shared_rate_and_back_to_a_critic_rate_of_its_own(
    tmp_path_factory, tmp_path
):
    src, _ = trained_run(tmp_path_factory, "olaf_stand")  # the default: a critic rate
    run_dir = tmp_path / src.name
    shutil.copytree(src, run_dir)

    def groups(n: int) -> list[dict]:
        data = torch.load(run_dir / f"model_{n}.pt", map_location="cpu", weights_only=False)
        return data["optimizer_state_dict"]["param_groups"]

    assert [len(g["params"]) for g in groups(2)] == [9, 8]  # actor (with its std), critic
    assert groups(2)[1]["lr"] == 1e-4
    out = run("train.py", f"resume={run_dir}", "runner.max_iterations=3",
              "ppo.critic_learning_rate=null")  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    assert len(groups(3)) == 1  # rsl-rl's one group
    out = run("train.py", f"resume={run_dir}", "runner.max_iterations=4",
              "ppo.critic_learning_rate=2e-4")  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    assert [len(g["params"]) for g in groups(4)] == [9, 8] and groups(4)[1]["lr"] == 2e-4

"""No host-device synchronisation inside ``OlafEnv.step``: the guard, mask resets that equal
index resets, the episode-statistics ring buffer, and the once-per-iteration overflow check."""

import collections
import dataclasses

import pytest
import torch
import warp as wp

from olaf import worlds as W
from olaf.env import OlafEnv
from olaf.episode_log import EpisodeLog
from olaf.profiling import HostSyncError, no_host_sync
from olaf.sim import SimulationOverflowError
from olaf.tasks import ResetCfg, load_task

NUM = 4

# The recorded step, host-sync checks and launch counts are the MuJoCo-Warp backend's.
WARP = "sim.backend=warp"


@pytest.fixture(scope="module", params=["olaf_stand", "olaf_walk"])
def env(request, robot):
    """As training builds it: no overflow check inside the step."""
    cfg = load_task(request.param, [WARP, "episode_length_s=1.0"])
    cfg = dataclasses.replace(cfg, reset=ResetCfg(0.0, 0.0, 0.0))
    return OlafEnv(
        cfg, num_envs=NUM, device="cpu", robot=robot, health_check_every=0, reset_by_mask=True
    )


# ---------------------------------------------------------------------------------------------
# The guard.


@pytest.mark.parametrize(
    "sync",
    [
        lambda x: x.sum().item(),
        lambda x: x.tolist(),
        lambda x: x.cpu(),
        lambda x: x.numpy(),
        lambda x: x.nonzero(),
        lambda x: torch.nonzero(x),
        lambda x: torch.where(x > 0),
        lambda x: bool(x.any()),
        lambda x: float(x[0]),
        lambda x: x[x > 0],
        lambda x: x.__setitem__(x > 0, 0.0),
        lambda x: x[[0, 1]],
        lambda x: torch.tensor([1.0, 2.0]),
        lambda x: torch.as_tensor([1, 2], device=x.device),
        lambda x: wp.synchronize(),
        lambda x: wp.zeros(2, device="cpu").numpy(),
    ],
)
def test_the_guard_raises_on_host_syncs_and_lets_go_after(sync):
    x = torch.arange(4.0)
    with pytest.raises(HostSyncError), no_host_sync():
        sync(x)
    sync(x)  # everything back to normal


def test_the_guard_allows_what_does_not_sync():
    x = torch.arange(4.0)
    ids = torch.tensor([0, 2])
    with no_host_sync():
        assert len(x) == 4 and x.shape[0] == 4  # shape, not data
        mask = x > 1
        y = torch.where(mask, x, 0.0)
        y[ids] = 1.0
        assert torch.as_tensor(y, device=y.device) is y
        W.assign(y, mask, -x)
    assert y.tolist() == [1.0, 0.0, -2.0, -3.0]


@pytest.mark.parametrize(
    "value",
    [7, 7.5, True, torch.full((4, 2), 7.5), torch.full((4, 2), 7.5, dtype=torch.float64)],
    ids=["int", "float", "bool", "tensor", "other dtype"],
)
def test_a_mask_assignment_changes_only_the_masked_rows_in_place(value):
    """A number, a tensor of the destination's dtype and one of another dtype (cast) alike."""
    dst = torch.zeros(4, 2)
    buffer = dst.data_ptr()
    mask = torch.tensor([True, False, True, False])
    expect = dst.clone()
    expect[mask] = torch.as_tensor(value, dtype=dst.dtype).expand(4, 2)[mask]
    with no_host_sync():
        W.assign(dst, mask, value)
    assert dst.data_ptr() == buffer  # a recorded step reads it where it is
    assert torch.equal(dst, expect)


def test_uniform_draws_stay_within_the_config_bounds():
    x = W.uniform((2000, 3), (-0.5, 2.0), "cpu")
    assert x.shape == (2000, 3) and x.min() >= -0.5 and x.max() < 2.0
    assert abs(x.mean().item() - 0.75) < 0.05  # uniform: mean at the middle
    assert torch.equal(W.uniform(5, (1.5, 1.5), "cpu"), torch.full((5,), 1.5))
    y = W.uniform(2000, (0.3, -0.3), "cpu")  # either order: a noise amplitude may be negative
    assert y.min() >= -0.3 and y.max() <= 0.3 and y.min() < -0.2 and y.max() > 0.2


# ---------------------------------------------------------------------------------------------
# The step.


def test_env_step_has_no_host_sync_with_resets_and_interval_events(env):
    env.reset_worlds(torch.arange(NUM))
    push = next(
        i for i, t in enumerate(env.events._terms["interval"]) if t[0].name == "push_torso"
    )  # fmt: skip
    # Due in the first step: a time-out in world 0, a failure in world 3, a push in world 1 and
    # every world's disturbance clock.
    env.episode_step[0] = env.max_episode_steps - 1
    env.sim.views.qvel[3, 7] = float("nan")
    env.events._time_left[push][1] = 0.0
    for t in env.events._time_left[:push] + env.events._time_left[push + 1 :]:
        t.fill_(0.0)
    actions = [torch.randn(NUM, env.num_actions) for _ in range(5)]
    with no_host_sync():
        _, reward, terminated, truncated, extras = env.step(actions[0])
        first = (terminated.clone(), truncated.clone(), env.episode_step.clone())
        pushed = env.wrenches.push.abs().sum(dim=1)
        disturbed = env.wrenches.disturbance.abs().sum(dim=(1, 2))
        for a in actions[1:]:
            env.step(a)
    terminated, truncated, steps = first
    assert truncated.tolist() == [True, False, False, False]
    assert terminated[3] and not terminated[:3].any()
    assert steps.tolist() == [0, 1, 1, 0]  # the finished worlds restarted
    assert pushed[1] > 0 and (pushed[[0, 2, 3]] == 0).all()  # the push landed in world 1 alone
    # disturbances in the worlds that ran on; the restarted ones had their clocks redrawn
    assert (disturbed[[1, 2]] > 0).all() and (disturbed[[0, 3]] == 0).all()
    assert all((t > 0).all() for t in env.events._time_left)  # clocks redrawn
    assert torch.isfinite(reward).all() and torch.isfinite(env.obs["policy"]).all()
    keys = env.rewards.episode_log_keys + env.terminations.episode_log_keys
    assert sorted(extras["log"]) == sorted(keys)
    assert all(torch.isfinite(v) for v in extras["log"].values())


def test_the_benchmark_reports_no_sync_or_the_offending_call(env):
    from olaf.bench.env import host_sync_check

    assert host_sync_check(env, 2) == "none"
    step = env.step
    env.step = lambda a: (a.sum().item(), step(a))
    try:
        report = host_sync_check(env, 2)
    finally:
        del env.step
    assert report.startswith("Tensor.item()") and "test_sync.py" in report


# ---------------------------------------------------------------------------------------------
# Mask resets equal index resets.


def per_world_state(env) -> dict[str, torch.Tensor]:
    """Copies of everything per world a reset may touch (state, model fields, env buffers)."""
    sim, v = env.sim, env.sim.views
    out = {f"sim{i}": x.clone() for i, x in enumerate(sim._state_views()) if x.shape[0] == NUM}
    for name in ("xpos", "xquat", "cvel", "site_xpos", "subtree_com", "show_targets"):
        out[name] = getattr(v, name).clone()
    out.update({f"field/{n}": sim.get_field(n).clone() for n in sim.field_names})
    out["subtreemass"] = wp.to_torch(sim.model.body_subtreemass).clone()
    for name in ("phase", "path_frame", "episode_step", "qd_previous"):
        out[name] = getattr(env, name).clone()
    out["command"], out["command_time"] = env.commands.command.clone(), env.commands.time_left
    out["command_time"] = out["command_time"].clone()
    for owner in ("actions", "wrenches", "privileged"):
        for k, x in vars(getattr(env, owner)).items():
            if isinstance(x, torch.Tensor) and x.shape[:1] == (NUM,) and k != "disturbance_bodies":
                out[f"{owner}.{k}"] = x.clone()
    for i, t in enumerate(env.events._time_left):
        out[f"clock{i}"] = t.clone()
    for f in dataclasses.fields(env.ref):
        out[f"ref.{f.name}"] = getattr(env.ref, f.name).clone()
    for f in dataclasses.fields(env.state):
        out[f"state.{f.name}"] = getattr(env.state, f.name).clone()
    return out


def changed_rows(before, after) -> dict[str, set[int]]:
    out = {}
    for k, x in before.items():
        y = after[k]
        if x.shape[0] != NUM:  # a batched model field of shape (1, ...) is not per world
            continue
        same = (x == y) | (torch.isnan(x) & torch.isnan(y)) if x.is_floating_point() else x == y
        out[k] = {i for i in range(NUM) if not same[i].all()}
    return out


def assert_reset_invariants(env, worlds):
    w = list(worlds)
    assert (env.episode_step[w] == 0).all()
    assert env.tracking_error()[w].max() < 1e-4  # on the reference (reset noise is 0 here)
    held = env.q_default + env.action_scale * env.actions.previous
    torch.testing.assert_close(held[w], env.sim.views.q_target[w], atol=1e-5, rtol=0)
    assert (env.wrenches.push[w] == 0).all() and (env.wrenches.disturbance[w] == 0).all()
    assert not env.sim.views.diverged[w].any()
    mu = env.privileged.friction[w]
    assert ((mu >= 0.4) & (mu <= 1.2)).all()
    assert (env.commands.command[w] >= env.commands.low).all()
    assert (env.commands.command[w] <= env.commands.high).all()
    assert all((t[w] > 0).all() for t in env.events._time_left)


def test_a_mask_reset_changes_exactly_the_worlds_an_index_reset_changes(env):
    env.reset_worlds(torch.arange(NUM))
    for _ in range(3):
        env.step(0.3 * torch.randn(NUM, env.num_actions))
    worlds = [1, 3]
    mask = torch.zeros(NUM, dtype=torch.bool)
    mask[worlds] = True
    changed = {}
    for form, sel in (("ids", torch.tensor(worlds)), ("mask", mask)):
        before = per_world_state(env)
        env.reset_worlds(sel)
        after = per_world_state(env)
        changed[form] = changed_rows(before, after)
        assert set().union(*changed[form].values()) == set(worlds), form
        assert_reset_invariants(env, worlds)
        env.step(0.3 * torch.randn(NUM, env.num_actions))  # a different state for the next form
    # the same tensors change either way (a clipped value may stay on its bound by chance)
    clipped = {"state.temperature_clipped", "state.temperature_rate_clipped"}
    keys = {form: {k for k, rows in c.items() if rows} - clipped for form, c in changed.items()}
    assert keys["ids"] == keys["mask"]
    # a mask that selects nothing changes nothing, bit for bit
    before = per_world_state(env)
    env.reset_worlds(torch.zeros(NUM, dtype=torch.bool))
    assert not set().union(*changed_rows(before, per_world_state(env)).values())


def test_simulator_reset_and_set_field_take_a_mask(env):
    sim = env.sim
    mask = torch.tensor([False, True, False, True])
    before = sim.get_field("kp").clone()
    sim.set_field("kp", mask, sim.field_default("kp") * 2.0)
    doubled = (2.0 * sim.field_default("kp")).expand(2, -1)
    torch.testing.assert_close(sim.get_field("kp")[mask], doubled, rtol=0, atol=0)
    assert torch.equal(sim.get_field("kp")[~mask], before[~mask])
    sim.set_field("kp", mask, before)
    qvel = sim.views.qvel.clone()
    sim.reset(mask)  # defaults: the init keyframe, at rest
    assert (sim.views.qvel[mask] == 0).all() and torch.equal(sim.views.qvel[~mask], qvel[~mask])
    with pytest.raises(ValueError, match="world mask must have shape"):
        sim.reset(torch.ones(NUM + 1, dtype=torch.bool))
    env.reset_worlds(torch.arange(NUM))


# ---------------------------------------------------------------------------------------------
# Episode statistics.


@pytest.mark.parametrize("size", [1, 5, 100])
def test_the_episode_ring_buffer_is_the_mean_of_the_last_finished_episodes(size):
    g = torch.Generator().manual_seed(0)
    n, keys = 8, ["a", "b", "c"]
    log = EpisodeLog(keys, size, "cpu")
    deque = collections.deque(maxlen=size)
    assert all(v == 0 for v in log.means().values())  # before any episode: 0, not NaN
    for step in range(60):
        p = 0.0 if step < 3 else (1.0 if step == 10 else 0.3)  # none, some, all at once
        done = torch.rand(n, generator=g) < p
        values = torch.randn(n, len(keys), generator=g)
        log.add(done, values)
        deque.extend(values[done].tolist())
        means = log.means()
        if not deque:
            assert all(v == 0 for v in means.values())
            continue
        expected = torch.tensor(list(deque)).mean(dim=0)
        got = torch.stack([means[k] for k in keys])
        torch.testing.assert_close(got, expected, rtol=1e-5, atol=1e-6)
        assert int(log.filled) == len(deque)


def test_the_step_logs_the_mean_of_the_finished_episodes(env):
    env.reset_worlds(torch.arange(NUM))
    keys = env.rewards.episode_log_keys + env.terminations.episode_log_keys
    saved, env.episode_log = env.episode_log, EpisodeLog(keys, NUM, env.device)
    try:
        env.episode_step[:] = env.max_episode_steps - 1  # all four time out in this step
        sums = torch.rand_like(env.rewards.episode_sums)
        env.rewards.episode_sums.copy_(sums)
        _, _, _, truncated, extras = env.step(torch.zeros(NUM, env.num_actions))
        assert truncated.all() and int(env.episode_log.filled) == NUM
        final = sums + env.rewards.last_terms * env.rewards._weights  # with the last step's reward
        expected = final.mean(dim=0) / env.cfg.episode_length_s
        got = torch.stack([extras["log"][k] for k in env.rewards.episode_log_keys])
        torch.testing.assert_close(got, expected)
        assert extras["log"]["Episode_Termination/time_out"] == 1.0
        assert (env.rewards.episode_sums == 0).all()  # the next episodes start from 0
    finally:
        env.episode_log = saved


# ---------------------------------------------------------------------------------------------
# The overflow check, once per training iteration.


def test_an_overflow_raises_at_the_end_of_the_training_iteration(robot):
    from olaf.rl.runner import OlafRunner
    from olaf.rl.vecenv import OlafVecEnv
    from olaf.train_cfg import ModelCfg, RunnerCfg, TrainCfg

    cfg = load_task("olaf_stand", [WARP, "sim.nconmax=4"])  # far too few contacts
    env = OlafEnv(
        cfg, num_envs=2, device="cpu", robot=robot, health_check_every=0, reset_by_mask=True
    )
    with no_host_sync():  # the step itself never checks
        env.step(torch.zeros(2, env.num_actions))
    small = ModelCfg(hidden_dims=(16,))
    train = TrainCfg(device="cpu", actor=small, critic=small, runner=RunnerCfg(num_steps_per_env=2))
    runner = OlafRunner(OlafVecEnv(env), train, None, "cpu", {})
    with pytest.raises(SimulationOverflowError, match="raise nconmax"):
        runner.learn(1)


def test_launches_are_counted_per_stage_and_the_mask_reset_is_the_price(env):
    """The profile says where a GPU's kernel launches would go: every stage of the step does
    device work, physics is one Warp graph (a handful of torch ops around it), and a reset by
    mask computes a reset for every world each step."""
    from olaf.profiling import launches_by_stage

    by_mask = launches_by_stage(env, steps=2)
    stages = {"actions", "physics", "reference", "terminations_rewards", "observations"}
    assert stages <= set(by_mask) and all(by_mask[s] > 0 for s in stages)
    assert by_mask["physics"] < 10 < by_mask["reference"]
    env.reset_worlds(torch.arange(NUM))  # fresh episodes: none ends in the next 2 steps
    env.reset_by_mask = False
    try:
        by_index = launches_by_stage(env, steps=2)
    finally:
        env.reset_by_mask = True
    assert by_index.get("resets", 0) < 0.2 * by_mask["resets"]


def test_pooled_starts_land_where_worlds_reset_and_are_redrawn_on_schedule(robot):
    """sim.reset_pool_every: the mask reset copies each finished world's pooled draw (command,
    phase, path frame, start pose) in; the pool is drawn again every N steps, in place."""
    cfg = load_task("olaf_walk", [WARP, "episode_length_s=1.0", "sim.reset_pool_every=4"])
    env = OlafEnv(
        cfg, num_envs=NUM, device="cpu", robot=robot, health_check_every=0, reset_by_mask=True
    )
    pool = env._start_pool
    buffers = {k: v for k, v in pool.items() if k != "ref"}
    qpos_drawn = pool["qpos"].clone()
    zero = torch.zeros(NUM, env.num_actions)
    for _ in range(3):
        env.step(zero)
    assert torch.equal(pool["qpos"], qpos_drawn)  # not yet redrawn
    env.step(zero)
    assert not torch.equal(pool["qpos"], qpos_drawn)  # redrawn at the 4th step, in place
    assert all(pool[k] is v for k, v in buffers.items())
    env.episode_step[1] = env.max_episode_steps - 1  # world 1 times out at the next step
    drawn = {k: pool[k].clone() for k in ("command", "phase", "frame", "qpos")}
    with no_host_sync():
        env.step(zero)
    assert int(env.episode_step[1]) == 0 and int(env.episode_step[0]) > 0
    torch.testing.assert_close(env.commands.command[1], drawn["command"][1])
    torch.testing.assert_close(env.path_frame[1, 2], drawn["frame"][1, 2])
    torch.testing.assert_close(env.sim.views.qpos[1, 3:7], drawn["qpos"][1, 3:7])
    assert not torch.equal(env.commands.command[0], drawn["command"][0])  # the others keep theirs

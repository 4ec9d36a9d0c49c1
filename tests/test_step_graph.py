"""The step recorded as one CUDA graph (``olaf.step_graph``), checked on the CPU through its eager
twin (``StepGraph(record=False)``: the same body, pin and copies every step, no graph).

A replayed graph reads and writes the memory it was recorded with, and runs none of the step's
Python: so the state must never move, and the step must keep no host-side state."""

import dataclasses
import gc
import types

import pytest
import torch

from olaf.bench.step_graph import compare_steps, graph_verdict
from olaf.config import ConfigError
from olaf.env import OlafEnv
from olaf.step_graph import StepGraph, format_path, host_values, state_tensors
from olaf.tasks import load_task

NUM = 4

# The recorded step, host-sync checks and launch counts are the MuJoCo-Warp backend's.
WARP = "sim.backend=warp"


def _env(robot, task, *overrides):
    # 0.5 s episodes: time-outs, and so mask resets that land, within the test
    cfg = load_task(task, [WARP, "episode_length_s=0.5", *overrides])
    return OlafEnv(
        cfg, num_envs=NUM, device="cpu", robot=robot, health_check_every=0, reset_by_mask=True
    )


@pytest.fixture(scope="module", params=["olaf_stand", "olaf_walk"])
def twins(request, robot):
    """An eager environment and one stepped by StepGraph's eager twin, in the same state."""
    eager, pinned = _env(robot, request.param), _env(robot, request.param)
    pinned.step_graph = StepGraph(pinned, record=False)
    zero = torch.zeros(NUM, eager.num_actions)
    for _ in range(pinned.step_graph.steps_at_construction):
        eager.step(zero)
    return eager, pinned


def test_a_recorded_step_keeps_its_state_in_place_and_steps_like_the_eager_step(twins):
    eager, pinned = twins
    before = {p: t for p, t in state_tensors(pinned).items()}
    ptrs = {p: t.data_ptr() for p, t in before.items()}
    gen = torch.Generator().manual_seed(3)
    for i in range(40):  # 0.8 s: every world times out and resets at least once
        action = 0.5 * torch.randn(NUM, eager.num_actions, generator=gen)
        torch.manual_seed(100 + i)
        obs_e, rew_e, term_e, trunc_e, extras_e = eager.step(action)
        torch.manual_seed(100 + i)
        obs_p, rew_p, term_p, trunc_p, extras_p = pinned.step(action)
        for group in obs_e:
            torch.testing.assert_close(obs_p[group], obs_e[group], rtol=0, atol=0)
        torch.testing.assert_close(rew_p, rew_e, rtol=0, atol=0)
        assert torch.equal(term_p, term_e) and torch.equal(trunc_p, trunc_e)
        assert extras_p["log"].keys() == extras_e["log"].keys()
        for k, v in extras_e["log"].items():
            torch.testing.assert_close(extras_p["log"][k], v.float(), rtol=0, atol=0)
    assert int(pinned.episode_step.max()) < 40, "no world reset: the test proves less"
    after = state_tensors(pinned)
    moved = [format_path(p) for p, t in before.items() if after[p] is not t]
    assert not moved, f"state tensors moved: {moved}"
    assert all(after[p].data_ptr() == ptr for p, ptr in ptrs.items())


def _every_tensor_reachable(root, skip) -> list[torch.Tensor]:
    """Every tensor reachable from ``root`` by the garbage collector's references (functions:
    through their closures and defaults, not their globals; not through modules or classes)."""
    seen, out, todo = {id(o) for o in skip}, [], [root]
    while todo:
        o = todo.pop()
        if id(o) in seen:
            continue
        seen.add(id(o))
        if isinstance(o, torch.Tensor):
            out.append(o)
        elif isinstance(o, types.FunctionType):
            cells = [c.cell_contents for c in o.__closure__ or () if c.cell_contents is not None]
            todo += cells + list(o.__defaults__ or ())
        elif not isinstance(o, types.ModuleType | type | types.CodeType | types.FrameType):
            todo += gc.get_referents(o)
    return out


def test_the_pinned_state_is_every_tensor_the_environment_holds(twins):
    """What the eager twin cannot show: a tensor the walk missed would be read from a stale
    address by a real replay. The walk must find every tensor the environment reaches."""
    _, env = twins
    pinned = {id(t) for t in state_tensors(env).values()}
    held = _every_tensor_reachable(env, skip=(env.step_graph, env.timer))
    missed = [tuple(t.shape) for t in held if id(t) not in pinned]
    assert len(held) > 100 and not missed, f"tensors outside the walk: {missed}"


def test_the_replay_returns_new_tensors_each_step_as_the_eager_step_does(twins):
    """rsl-rl keeps one step's observations while it takes the next."""
    _, pinned = twins
    zero = torch.zeros(NUM, pinned.num_actions)
    first = pinned.step(zero)
    kept = first[0]["policy"].clone()
    second = pinned.step(zero)
    assert torch.equal(first[0]["policy"], kept)
    assert first[0]["policy"].data_ptr() != second[0]["policy"].data_ptr()
    assert first[1].data_ptr() != second[1].data_ptr()


def test_the_step_body_keeps_no_host_side_state(twins):
    """What a replay cannot redo: the host's per-step work is after_step's."""
    _, env = twins
    before = host_values(env)
    env.step_body(torch.zeros(NUM, env.num_actions))
    env.step_graph.pin()  # as the recorded step ends
    changed = {format_path(p) for p, v in host_values(env).items() if before.get(p) != v}
    assert not changed


def test_pin_puts_a_replaced_state_tensor_back_into_its_buffer(twins):
    _, env = twins
    graph = env.step_graph
    buffer = env.phase
    env.phase = torch.full_like(buffer, 0.25)
    graph.pin()
    assert env.phase is buffer and torch.all(buffer == 0.25)


def test_pin_refuses_state_whose_shape_changed_and_state_created_after_the_warm_up(twins):
    _, env = twins
    graph, buffer = env.step_graph, env.phase
    env.phase = torch.zeros(NUM + 1)
    with pytest.raises(RuntimeError, match="shape or dtype of env.phase"):
        graph.pin()
    env.phase = buffer
    env.new_state = torch.zeros(NUM)
    try:
        with pytest.raises(RuntimeError, match="new state env.new_state"):
            graph.pin()
    finally:
        del env.new_state


def test_a_reset_between_replays_lands_where_the_graph_reads(twins):
    _, env = twins
    paths = state_tensors(env)
    env.reset_worlds(torch.tensor([1, 2]))
    moved = [format_path(p) for p, t in state_tensors(env).items() if paths.get(p) is not t]
    assert not moved


def test_cuda_graph_on_the_cpu_is_a_one_line_config_error(robot):
    cfg = load_task("olaf_stand", ["sim.cuda_graph=true"])
    with pytest.raises(ConfigError, match="sim.cuda_graph=true needs a CUDA device"):
        OlafEnv(cfg, num_envs=2, device="cpu", robot=robot)


def test_cuda_graph_needs_mask_resets(robot, monkeypatch):
    env = _env(robot, "olaf_stand")
    env.reset_by_mask, env.device = False, torch.device("cuda")
    with pytest.raises(ConfigError, match="sim.reset_by_mask"):
        env._use_cuda_graph(True)
    assert not dataclasses.asdict(load_task("olaf_walk").sim)["cuda_graph"]


def test_pooled_starts_are_state_a_recorded_step_reads_in_place(robot):
    """sim.reset_pool_every redraws the pool between steps (host side), in place: the recorded
    step, reading the pool where it was, steps like the eager one."""
    eager = _env(robot, "olaf_walk", "sim.reset_pool_every=3")
    pinned = _env(robot, "olaf_walk", "sim.reset_pool_every=3")
    pinned.step_graph = StepGraph(pinned, record=False)
    zero = torch.zeros(NUM, eager.num_actions)
    for _ in range(pinned.step_graph.steps_at_construction):
        eager.step(zero)
    pool = dict(pinned._start_pool)
    for i in range(30):  # 0.6 s: time-outs at 0.5 s take pooled starts
        torch.manual_seed(i)
        obs_e = eager.step(zero)[0]
        torch.manual_seed(i)
        obs_p = pinned.step(zero)[0]
        torch.testing.assert_close(obs_p["critic"], obs_e["critic"], rtol=0, atol=0)
    assert all(pinned._start_pool[k] is v for k, v in pool.items())


def test_the_graph_check_passes_a_step_that_matches_the_eager_one_and_fails_one_that_does_not(
    robot,
):
    """check_step_graph's comparison and verdict, on the CPU: the eager twin of the recorded
    step matches the eager step exactly; a step with its PD targets off by 0.05 rad at one joint
    is caught, even with a second eager run as the noise floor."""
    eager, twin, pinned, off = (_env(robot, "olaf_walk") for _ in range(4))
    pinned.step_graph = StepGraph(pinned, record=False)
    off.q_default[..., 0] += 0.05
    zero = torch.zeros(NUM, eager.num_actions)
    for env in (eager, twin, off):
        for _ in range(pinned.step_graph.steps_at_construction):
            env.step(zero)
    cmp = compare_steps(eager, {"recorded": pinned, "eager_twin": twin, "off": off}, steps=10)
    diffs = cmp["max_abs_diff"]
    assert cmp["worlds_compared"] == NUM and len(cmp["qpos_diff_by_step"]["recorded"]) == 10
    assert diffs["recorded"] == diffs["eager_twin"] == {"qpos": 0, "critic_obs": 0, "reward": 0}
    passed, reason = graph_verdict(diffs["recorded"], diffs["eager_twin"])
    assert passed, reason
    passed, reason = graph_verdict(diffs["off"], diffs["eager_twin"])
    assert not passed and diffs["off"]["qpos"] > 1e-3, reason


def test_a_nan_in_the_recorded_step_fails_the_graph_check():
    same = {"qpos": 0.0, "critic_obs": 0.0, "reward": 0.0}
    assert graph_verdict(same, same)[0]
    assert not graph_verdict({**same, "qpos": float("nan")}, same)[0]
    assert not graph_verdict({**same, "reward": 2e-3}, same)[0]
    assert graph_verdict({**same, "reward": 2e-3}, {**same, "reward": 1e-3})[0]  # GPU noise


def test_a_restart_of_every_world_reaches_the_recorded_step(twins):
    """``OlafEnv.restart`` (after pretraining) hands the recorded step new starts: the steps
    after it equal the eager environment's, restarted the same way."""
    eager, pinned = twins
    zero = torch.zeros(NUM, eager.num_actions)
    for env in (eager, pinned):
        torch.manual_seed(7)
        env.restart()
    for i in range(3):
        torch.manual_seed(200 + i)
        obs_e, rew_e, *_ = eager.step(zero)
        torch.manual_seed(200 + i)
        obs_p, rew_p, *_ = pinned.step(zero)
        assert (pinned.episode_step == i + 1).all()
        for group in obs_e:
            torch.testing.assert_close(obs_p[group], obs_e[group], rtol=0, atol=0)
        torch.testing.assert_close(rew_p, rew_e, rtol=0, atol=0)

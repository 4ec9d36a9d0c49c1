"""The runtime (paper, "Runtime"): exported policies load, the observation in C MuJoCo is the
training one, the Animation Engine layers its three stages, switching between standing and
walking has no jump, and a short show runs on the CPU.

The policies here are stand-ins until trained ones exist: the PD-on-reference "policy"
(``ReferenceStandIn``, a = (q_ref - q_default) / scale) and small TorchScript/ONNX networks.
The stand-in holds Olaf up while standing; walking shows use the runtime's harness (torso
springs, as on a gantry), which only exercises the machinery.
"""

import dataclasses
import json
import math
import warnings

import mujoco
import numpy as np
import pytest
import torch

from olaf.kinds import COMMAND_NAMES
from olaf.runtime import animation as an
from olaf.runtime.joystick import IdleSource, KeyboardSource, ShowScript
from olaf.runtime.policy import METADATA_FILE, Policy, PolicyError
from olaf.runtime.switching import RateLimiter, crossed, plan_switch, rates_for

BACKGROUND = ["breathing", "eye_idle", "arm_idle", "neck_idle"]


# ---------------------------------------------------------------------------------------------
# Exported policy files.


class _Net(torch.nn.Module):
    """Shaped like olaf.rl.export's ExportedPolicy: obs -> (actions, joint targets)."""

    def __init__(self, obs_dim, q_default, scale, gain=0.0):
        super().__init__()
        self.lin = torch.nn.Linear(obs_dim, 15)
        with torch.no_grad():
            self.lin.weight.mul_(gain)
            self.lin.bias.zero_()
        self.register_buffer("q_default", torch.tensor(q_default, dtype=torch.float32))
        self.register_buffer("scale", torch.tensor(scale, dtype=torch.float32))

    def forward(self, obs):
        a = self.lin(obs)
        return a, self.q_default + self.scale * a.clamp(-10.0, 10.0)


def _actions(net, obs) -> np.ndarray:
    with torch.no_grad():
        return net(torch.tensor(obs, dtype=torch.float32)[None])[0][0].double().numpy()


def _metadata(robot, task, layout):
    from olaf.tasks import load_task

    cfg = load_task(task)
    neck = set(robot.groups["neck"])
    names = list(robot.groups["backbone"])
    offset, terms = 0, []
    obs_cfg = cfg.observations["policy"].terms
    for name, size in layout:  # as olaf.rl.export records them
        t = obs_cfg[name]
        terms.append(
            {"name": name, "size": size, "offset": offset, "scale": t.scale, "clip": t.clip}
        )
        offset += size
    return {
        "task": task,
        "joint_names": names,
        "default_joint_pos": robot.default_joint_pos("backbone").tolist(),
        "action_scale": [
            cfg.actions.scale_neck if n in neck else cfg.actions.scale_legs for n in names
        ],
        "action_clip": cfg.actions.clip,
        "command_names": list(COMMAND_NAMES[cfg.kind]),
        "observation_dim": offset,
        "observation_terms": terms,
        "policy_dt_s": 0.02,
    }


def _write_torchscript(path, robot, task, layout, gain=0.0, metadata=True):
    meta = _metadata(robot, task, layout)
    net = _Net(meta["observation_dim"], meta["default_joint_pos"], meta["action_scale"], gain)
    files = {METADATA_FILE: json.dumps(meta)} if metadata else {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # torch.jit: what the export uses
        torch.jit.save(torch.jit.script(net), str(path), _extra_files=files)
    return net, meta


def _append_onnx_metadata(path, key: str, value: str) -> None:
    """ModelProto.metadata_props (field 14) appended to the serialized model: protobuf merges
    repeated fields, so this is what onnx.save would write (no onnx package needed)."""

    def varint(n):
        out = bytearray()
        while True:
            b, n = n & 0x7F, n >> 7
            out.append(b | (0x80 if n else 0))
            if not n:
                return bytes(out)

    def field(num, payload: bytes):
        return varint(num << 3 | 2) + varint(len(payload)) + payload

    entry = field(1, key.encode()) + field(2, value.encode())
    with open(path, "ab") as f:
        f.write(field(14, entry))


@pytest.fixture(scope="module")
def walk_layout(robot):
    from olaf.runtime.observation import MujocoEnvView

    return _layout(robot, "olaf_walk", MujocoEnvView)


@pytest.fixture(scope="module")
def stand_layout(robot):
    from olaf.runtime.observation import MujocoEnvView

    return _layout(robot, "olaf_stand", MujocoEnvView)


def _layout(robot, task, view_cls):
    from olaf.kinds import build_generator
    from olaf.sim.native import NativeActuators
    from olaf.tasks import load_task

    cfg = load_task(task)
    gen = build_generator(robot, cfg.kind, cfg.reference, progress=False)
    act = NativeActuators(robot)
    return view_cls(robot, act.model, cfg, act, 0.02, gen).layout


def test_torchscript_policy_loads_with_its_metadata(tmp_path, robot, walk_layout):
    net, meta = _write_torchscript(tmp_path / "policy.pt", robot, "olaf_walk", walk_layout, 0.1)
    p = Policy.load(tmp_path / "policy.pt")
    assert p.kind == "walk" and p.metadata.observation_terms == [tuple(t) for t in walk_layout]
    obs = np.random.default_rng(0).normal(size=meta["observation_dim"])
    a = p(obs)
    np.testing.assert_allclose(a, _actions(net, obs), atol=1e-6)
    expect = (net.q_default + net.scale * torch.tensor(a)).numpy()
    np.testing.assert_allclose(p.targets(a), expect, atol=1e-6)


def test_onnx_policy_loads_with_its_metadata(tmp_path, robot, stand_layout):
    ort = pytest.importorskip("onnxruntime")
    assert ort
    meta = _metadata(robot, "olaf_stand", stand_layout)
    net = _Net(meta["observation_dim"], meta["default_joint_pos"], meta["action_scale"], 0.1)
    path = tmp_path / "policy.onnx"
    torch.onnx.export(
        net, (torch.zeros(1, meta["observation_dim"]),), str(path), input_names=["obs"],
        output_names=["actions", "joint_targets"], dynamic_axes={"obs": {0: "batch"}},
        dynamo=False,
    )  # fmt: skip
    _append_onnx_metadata(path, METADATA_FILE, json.dumps(meta))
    p = Policy.load(path)
    assert p.kind == "stand" and p.metadata.task == "olaf_stand"
    obs = np.random.default_rng(1).normal(size=meta["observation_dim"])
    np.testing.assert_allclose(p(obs), _actions(net, obs), atol=1e-5)


def test_policy_files_that_cannot_be_used_say_why(tmp_path, robot, walk_layout):
    with pytest.raises(PolicyError, match="no such policy file"):
        Policy.load(tmp_path / "missing.pt")
    (tmp_path / "weights.h5").write_text("")
    with pytest.raises(PolicyError, match="unknown policy format"):
        Policy.load(tmp_path / "weights.h5")
    _write_torchscript(tmp_path / "bare.pt", robot, "olaf_walk", walk_layout, metadata=False)
    with pytest.raises(PolicyError, match="no metadata.json"):
        Policy.load(tmp_path / "bare.pt")
    # a sidecar policy.json (as the export also writes) is enough
    meta = _metadata(robot, "olaf_walk", walk_layout)
    (tmp_path / "bare.json").write_text(json.dumps(meta))
    assert Policy.load(tmp_path / "bare.pt").kind == "walk"
    # a damaged export: one line, not onnxruntime's traceback
    from olaf.paths import POLICY_DIR

    cut = tmp_path / "cut.onnx"
    cut.write_bytes((POLICY_DIR / "olaf_stand.onnx").read_bytes()[:3000])
    with pytest.raises(PolicyError, match="not a readable ONNX file"):
        Policy.load(cut)
    (tmp_path / "bare.json").write_text("{not json")
    with pytest.raises(PolicyError, match="bare.json: not readable JSON"):
        Policy.load(tmp_path / "bare.pt")


# ---------------------------------------------------------------------------------------------
# The observation: the training code on C MuJoCo state.


@pytest.mark.parametrize("task", ["olaf_stand", "olaf_walk"])
def test_runtime_observation_is_the_training_observation(robot, task):
    """State from a training env (MuJoCo-Warp) copied into C MuJoCo gives the same policy
    observation through the runtime's view, term by term (noise off in both)."""
    from olaf.env import OlafEnv
    from olaf.managers.observation import ObservationManager
    from olaf.runtime.observation import MujocoEnvView
    from olaf.sim.native import NativeActuators
    from olaf.tasks import load_task

    cfg = load_task(task)
    env = OlafEnv(cfg, num_envs=1, device="cpu")
    torch.manual_seed(0)
    for _ in range(4):
        env.step(0.3 * torch.randn(1, env.num_actions))
    v = env.sim.views
    data = mujoco.MjData(env.robot.model)
    data.qpos[:] = v.qpos[0].double().numpy()
    data.qvel[:] = v.qvel[0].double().numpy()
    mujoco.mj_forward(env.robot.model, data)
    act = NativeActuators(env.robot)
    act.temperature[0] = v.temperature[0]
    act.torque_sq_mean[0] = env.sim.accum.torque_sq_mean[0]
    view = MujocoEnvView(env.robot, env.robot.model, cfg, act, env.dt, env.reference)
    view.path_frame[:] = env.path_frame
    view.phase[:] = env.phase
    view.commands.command[:] = env.commands.command
    view.actions.current[:] = env.actions.current
    view.actions.previous[:] = env.actions.previous
    view.read(data)
    ours = view.observe()
    group = dataclasses.replace(cfg.observations["policy"], noise=False)
    theirs = ObservationManager({"policy": group}, env).compute()["policy"][0].double().numpy()
    assert view.layout == env.observations.layout["policy"]
    np.testing.assert_allclose(ours, theirs, atol=1e-6)
    assert np.abs(theirs).max() > 0.05  # a real state, not zeros


# ---------------------------------------------------------------------------------------------
# Animation engine.


def test_channel_interpolations_pass_through_their_keys():
    keys = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 0.5]])
    for interp in an.INTERPOLATIONS:
        ch = an.Channel(keys[:, 0], keys[:, 1], interp)
        for t, v in keys:
            assert ch(t) == pytest.approx(v)
        assert ch(-1.0) == 0.0 and ch(9.0) == 0.5  # held outside the keys
    smooth = an.Channel(keys[:, 0], keys[:, 1], "smooth")
    ts = np.linspace(0, 3, 301)
    assert max(smooth(t) for t in ts) <= 1.0 + 1e-12  # no overshoot
    assert an.Channel(keys[:, 0], keys[:, 1], "step")(1.5) == 1.0
    assert an.Channel(keys[:, 0], keys[:, 1], "linear")(0.25) == pytest.approx(0.25)


def test_clip_files_are_checked():
    with pytest.raises(an.AnimationError, match="unknown channel 'elbow'"):
        an.Clip.from_dict({"channels": {"elbow": [[0, 0], [1, 1]]}})
    with pytest.raises(an.AnimationError, match="interpolation"):
        an.Clip.from_dict({"channels": {"jaw": {"keys": [[0, 0]], "interpolation": "bezier"}}})
    with pytest.raises(an.AnimationError, match="must increase"):
        an.Clip.from_dict({"channels": {"jaw": [[0, 0], [0, 1]]}})
    with pytest.raises(an.AnimationError, match="unknown keys"):
        an.Clip.from_dict({"chanels": {}})


def test_the_library_has_idles_and_triggered_clips():
    lib = an.load_library()
    for name in BACKGROUND:
        assert lib[name].loop and lib[name].mode == "additive"
    for name in ("hello", "wave"):
        assert not lib[name].loop
        assert any(e.type == "audio" for e in lib[name].events)
    assert "jaw" in lib["hello"].channels  # a spoken line moves the jaw


@pytest.fixture(scope="module")
def library():
    return an.load_library()


def test_three_stages_layer_in_order(library):
    eng = an.AnimationEngine(library, neutral={"torso_height": 0.385}, background=["eye_idle"])
    i = an.CHANNEL_INDEX
    # stage 1: the eye loop saccades (t = 1.3 s: fixation at 0.18 rad) and wraps at 7.3 s
    pose, _ = eng.update(1.3, "stand")
    assert pose[i["left_eye_yaw"]] == pytest.approx(0.18)
    pose_wrapped, _ = eng.update(1.3 + 7.3, "stand")
    assert pose_wrapped[i["left_eye_yaw"]] == pytest.approx(0.18)
    # stage 2: a triggered absolute clip takes over its channels, by its fade weight
    eng = an.AnimationEngine(library, neutral={"torso_height": 0.385}, background=["eye_idle"])
    eng.update(9.9, "stand")
    eng.trigger("wave", 10.0)
    events = []
    for t in np.arange(10.0, 13.4, 0.02):
        pose, ev = eng.update(float(t), "stand")
        events += ev
        if abs(t - 11.1) < 0.01:  # mid-wave, fully faded in
            assert pose[i["right_shoulder_pitch"]] == pytest.approx(1.15, abs=1e-6)
            assert pose[i["left_eye_yaw"]] != 0.0  # the background still plays underneath
    audio = [e for e in events if e.type == "audio"]
    assert len(audio) == 1 and audio[0].name == "hi.wav" and audio[0].time == pytest.approx(10.5)
    assert any(e.type == "clip_end" for e in events) and not eng.busy
    # stage 3: the joystick adds gaze and posture standing, gaze and path velocity walking
    js = an.JoystickState(right_x=1.0, left_y=1.0, right_trigger=1.0)
    stand, _ = an.AnimationEngine(library).update(0.0, "stand", js)
    walk, _ = an.AnimationEngine(library).update(0.0, "walk", js)
    m = an.JoystickMapping()
    assert stand[i["neck_yaw"]] == walk[i["neck_yaw"]] == m.gaze_yaw[1]  # look right
    assert stand[i["torso_pitch"]] == m.lean_pitch[1] and stand[i["vx"]] == 0.0
    assert walk[i["vx"]] == m.vx[1] and walk[i["torso_pitch"]] == 0.0
    assert stand[i["torso_height"]] == m.height[1] and walk[i["vy"]] == m.vy[1]
    centred, _ = an.AnimationEngine(library).update(0.0, "walk", an.JoystickState())
    assert not centred.any()


def test_pose_splits_into_g_and_show_targets(library):
    pose = np.arange(len(an.CHANNELS), dtype=float)
    g = an.command_from_pose(pose, "walk")
    assert list(g) == [an.CHANNEL_INDEX[c] for c in COMMAND_NAMES["walk"]]
    assert len(an.command_from_pose(pose, "stand")) == 7
    assert list(an.show_targets_from_pose(pose)) == list(range(10))


def test_show_script_drives_sticks_and_commands(tmp_path):
    script = ShowScript.from_dict(
        {
            "duration": 5.0,
            "script": [
                {"time": 1.0, "do": "stick", "left": [0.0, 0.8], "ramp": 0.5},
                {"time": 2.0, "do": "walk"},
                {"time": 3.0, "do": "play", "clip": "wave"},
            ],
        }
    )
    assert script.read(0.5).left_y == 0.0
    assert script.read(1.25).left_y == pytest.approx(0.4)
    assert script.read(4.0).left_y == pytest.approx(0.8)  # held
    assert [c.action for c in script.commands(1.9, 2.0)] == ["walk"]
    assert [c.clip for c in script.commands(2.0, 3.5)] == ["wave"]
    with pytest.raises(an.AnimationError, match="'do' must be one of"):
        ShowScript.from_dict({"script": [{"time": 0.0, "do": "dance"}]})
    assert ShowScript.load("short").name == "short"  # shows load by name


def test_a_held_key_deflects_its_stick_at_the_thumbs_rate_and_lets_go_after_the_hold():
    kb = KeyboardSource(clips=["hello", "wave"], hold_s=0.5, rate=4.0)
    assert kb.read(0.0).left_y == 0.0
    for t in (0.0, 0.1, 0.2):  # a terminal's key repeat while "w" is held
        kb.press(t, "w")
    assert kb.read(0.1).left_y == pytest.approx(0.4)  # 4 per second: no jump
    assert kb.read(0.3).left_y == pytest.approx(1.0)  # full deflection
    assert kb.read(0.7).left_y == pytest.approx(1.0)  # 0.5 s after the last press: held
    assert kb.read(0.8).left_y == pytest.approx(0.6)  # released: back at the same rate
    assert kb.read(2.0).left_y == 0.0
    kb.press(2.0, "j")
    assert kb.read(2.1).right_x == pytest.approx(-0.4)  # gaze left


def test_keys_switch_walk_and_stand_play_clips_and_stop():
    kb = KeyboardSource(clips=["hello", "wave"])
    for t, keys in ((1.0, " "), (2.0, "2"), (3.0, " "), (3.5, "9"), (3.7, "\x1b[A"), (4.0, "x")):
        for key in keys:  # "9": no such clip; an arrow key's escape sequence: ignored
            kb.press(t, key)
    assert [(c.action, c.clip) for c in kb.commands(0.0, 2.5)] == [("walk", ""), ("play", "wave")]
    assert [c.action for c in kb.commands(2.5, 5.0)] == ["stand", "stop"]
    assert kb.commands(5.0, 6.0) == []
    typed = iter(["w", "", "x"])
    kb = KeyboardSource(keys=lambda: next(typed))  # a terminal: what was typed since last call
    assert kb.read(0.02).left_y > 0.0
    kb.read(0.04)
    assert [c.action for c in kb.commands(0.04, 0.06)] == ["stop"]


# ---------------------------------------------------------------------------------------------
# Switching.


def test_switch_plan_meets_in_double_support(robot):
    from olaf.kinds import build_generator

    walk, stand = (
        build_generator(robot, "walk", progress=False),
        build_generator(robot, "stand", progress=False),
    )
    plan = plan_switch(walk, stand)
    assert len(plan.phases) == 2 and abs(abs(plan.phases[1] - plan.phases[0]) - 0.5) < 0.02
    ref = walk(torch.zeros(2, 3), torch.zeros(2, 6), torch.tensor(plan.phases))
    assert torch.all(ref.contact == 1)  # both feet down
    assert plan.joint_gap < 0.01  # rad: the two references agree there
    # switching anywhere else (mid-swing, standing at the top of its range) would jump
    naive = walk(torch.zeros(1, 3), torch.zeros(1, 6), torch.tensor([0.33]))
    top = stand(torch.zeros(1, 3), torch.tensor([[0, 0, 0, 0, 0, 0, 0.40]]))
    assert (naive.joint_pos - top.joint_pos).abs().max() > 20 * plan.joint_gap


def test_phase_crossing_and_rate_limits():
    assert crossed(0.05, 0.08, (0.065, 0.565)) == 0.065
    assert crossed(0.98, 0.01, (0.0, 0.5)) == 0.0  # wraps
    assert crossed(0.1, 0.12, (0.065, 0.565)) is None
    lim = RateLimiter(rates_for("walk"), 0.02, np.zeros(6))
    out = lim.step(np.array([1.0, 0, 0, 1.0, 0, 0]))
    np.testing.assert_allclose(out[[0, 3]], [3.0 * 0.02, 0.8 * 0.02])


# ---------------------------------------------------------------------------------------------
# The runtime loop.


@pytest.fixture(scope="module")
def runtime(robot):
    from olaf.runtime.loop import Runtime

    return Runtime(source=IdleSource(duration=3.0, background=BACKGROUND), robot=robot)


def test_stand_in_holds_olaf_standing_with_the_idles(runtime):
    """Standing + background idles on the PD-on-reference stand-in, no harness: no fall, the
    idles move the show functions (a blink closes the eyelid). (Its speed is a benchmark's
    claim, not a test's: a loaded CI core would flip a wall-clock assertion.)"""
    runtime.source = IdleSource(duration=3.0, background=BACKGROUND)
    runtime.engine.set_background(BACKGROUND)
    runtime.reset()
    s = runtime.run(3.0)
    A = runtime.log.arrays()
    assert not s.fell and s.ticks == 150
    assert A["torso_pos"][:, 2].min() > 0.35 and A["torso_up"].min() > 0.98
    eyelid = A["show_targets"][:, 9]
    assert eyelid.max() > 1.0  # the blink at 2.2 s
    assert A["show_q"][:, 9].max() > 0.5  # ... and the lid moved
    assert runtime.stand_ins == ["stand", "walk"]


@pytest.fixture(scope="module")
def short_show(robot):
    from olaf.runtime.loop import Runtime, RuntimeOptions

    rt = Runtime(source=ShowScript.load("short"), robot=robot, options=RuntimeOptions(harness=True))
    summary = rt.run()
    return rt, summary, rt.log.arrays()


def test_short_show_runs_to_its_end(short_show):
    rt, s, A = short_show
    assert not s.fell and s.sim_seconds == pytest.approx(7.5)
    kinds = [k for _, k in s.switches]
    assert kinds == ["walk", "stand"]
    types = [(e.type, e.name) for e in s.events]
    assert ("audio", "hello.wav") in types and ("audio", "hi.wav") in types
    hello = next(e for e in s.events if e.name == "hello.wav")
    assert hello.time == pytest.approx(0.35)  # clip at 0.2 s + its event at 0.15 s
    # outputs per tick: g of the active policy, show targets, events
    assert A["command"].shape == (s.ticks, 7) and A["show_targets"].shape == (s.ticks, 10)
    walking = A["mode"] == "walk"
    assert np.isnan(A["command"][walking, 6]).all() and not np.isnan(A["command"][~walking]).any()
    assert A["path_frame"][walking][-1, 0] > 0.05  # it walked forward in the path frame
    jaw = A["show_q"][:, 4]
    assert jaw[(A["time"] > 0.4) & (A["time"] < 2.6)].max() > 0.25  # talking moves the jaw


def test_switches_are_continuous(short_show):
    rt, s, A = short_show
    dt = rt.dt
    g = A["command"]
    rates = {k: rates_for(k) for k in ("stand", "walk")}
    for k in range(1, len(g)):
        if A["mode"][k] == A["mode"][k - 1]:
            n = len(COMMAND_NAMES[A["mode"][k]])
            assert np.all(np.abs(g[k, :n] - g[k - 1, :n]) <= rates[A["mode"][k]] * dt + 1e-9)
    step = np.abs(np.diff(A["pd_targets"], axis=0)).max(axis=1)
    walking_steps = step[(A["mode"][1:] == "walk") & (A["mode"][:-1] == "walk")]
    for t_switch, kind in s.switches:
        k = int(np.argmin(np.abs(A["time"] - t_switch)))
        # no larger step in the PD targets than walking itself makes every tick
        assert step[k - 1 : k + 2].max() <= walking_steps.max(), (kind, step[k - 1 : k + 2])
        # neck commands carry over, the path frame carries over (no reset)
        assert np.abs(g[k, :3] - g[k - 1, :3]).max() <= 3.0 * dt + 1e-9
        assert np.abs(A["path_frame"][k, :2] - A["path_frame"][k - 1, :2]).max() < 0.01
        if kind == "stand":  # it stopped first, and stood in a double support
            assert (
                abs(A["phase"][k] - min(rt.plan.phases, key=lambda p: abs(p - A["phase"][k])))
                < 0.03
            )


def test_a_tick_outputs_g_show_targets_and_events(runtime):
    runtime.reset()
    runtime.engine.trigger("hello", 0.0)
    outs = [runtime.tick() for _ in range(10)]
    assert all(o.mode == "stand" and o.command.shape == (7,) for o in outs)
    assert all(o.show_targets.shape == o.show_actuator_targets.shape == (10,) for o in outs)
    audio = [e for o in outs for e in o.events if e.type == "audio"]
    assert len(audio) == 1 and audio[0].time == pytest.approx(0.15)
    # the fitted maps turn functional targets into servo targets (eye pitch is geared 1.3:1)
    o = outs[-1]
    assert o.show_actuator_targets[8] == pytest.approx(
        1.3025 * o.show_targets[8] + 0.0033, abs=1e-3
    )


def test_the_stage_timer_times_every_stage_of_a_tick_only_when_on(runtime):
    """olaf.bench.runtime's breakdown: switched on, every stage of a tick is timed once per tick;
    off (the default), a tick records nothing."""
    runtime.reset()
    runtime.timer.reset()
    for _ in range(3):
        runtime.tick()
    assert runtime.timer.mean_ms() == {}
    runtime.timer.enabled = True
    try:
        for _ in range(5):
            runtime.tick()
        counts = dict(runtime.timer.count)
    finally:
        runtime.timer.enabled = False
        runtime.timer.reset()
    expected = {"animation", "policy", "show_targets", "physics", "phase_path_frame", "record"}
    assert counts == dict.fromkeys(expected, 5)


def test_run_with_a_torchscript_policy(tmp_path, robot, stand_layout):
    """An exported-format stand policy file drives standing (zero-action net: the default pose
    under PD, which stands), its observation has the layout the file declares."""
    from olaf.runtime.loop import Runtime

    _write_torchscript(tmp_path / "stand.pt", robot, "olaf_stand", stand_layout, gain=0.0)
    p = Policy.load(tmp_path / "stand.pt")
    rt = Runtime({"stand": p}, source=IdleSource(duration=1.0), robot=robot)
    assert rt.stand_ins == ["walk"]
    s = rt.run(1.0)
    A = rt.log.arrays()
    assert not s.fell
    np.testing.assert_allclose(A["pd_targets"][-1], p.metadata.default_joint_pos, atol=1e-6)


def test_a_policy_trained_with_other_observation_scales_is_refused(tmp_path, robot, walk_layout):
    from olaf.runtime.loop import Runtime

    meta = _metadata(robot, "olaf_walk", walk_layout)
    for t in meta["observation_terms"]:
        if t["name"] == "joint_velocity":
            t["scale"] = 0.5  # the task scales it by 0.1
    net = _Net(meta["observation_dim"], meta["default_joint_pos"], meta["action_scale"])
    torch.jit.save(
        torch.jit.script(net),
        str(tmp_path / "w.pt"),
        _extra_files={METADATA_FILE: json.dumps(meta)},
    )
    with pytest.raises(ValueError, match="joint_velocity was scaled by 0.5"):
        Runtime({"walk": Policy.load(tmp_path / "w.pt")}, robot=robot)


def test_cli_writes_a_rerun_recording(tmp_path):
    from rerun.chunk import RrdReader

    from olaf.runtime.__main__ import main

    show = tmp_path / "mini.yaml"
    show.write_text(
        "name: mini\nduration: 1.0\nbackground: [eye_idle]\n"
        "script:\n  - {time: 0.1, do: play, clip: hello}\n"
    )
    out = tmp_path / "mini.rrd"
    assert main(["--show", str(show), "--rerun", str(out)]) == 0
    paths = {c.entity_path for c in RrdReader(str(out)).store().stream().to_chunks()}
    for p in ("/runtime/g/stand", "/runtime/show/target", "/runtime/events", "/world/path_frame"):
        assert p in paths
    # play's series too: temperature, foot velocity and tracking error
    for p in ("temperature", "foot_vz", "tracking_error/joints", "tracking_error/mean"):
        assert f"/runtime/{p}" in paths, p
    assert any(p.startswith("/world/robot/") for p in paths)


def test_the_demo_show_walks_its_square_without_a_fall_on_the_shipped_policies(robot):
    """The issue's claim, for trained policies: stand, talk, walk a square, turn, stop, wave, in
    C MuJoCo from the shipped ONNX files (OLAF_POLICIES=stand.onnx:walk.onnx for others). No
    harness, no stand-in; the torso travels the commanded path."""
    import os

    from olaf.runtime.loop import Runtime
    from olaf.runtime.policy import shipped_onnx
    from olaf.runtime.records import walked_distance

    paths = os.environ.get("OLAF_POLICIES")
    files = paths.split(":") if paths else shipped_onnx()  # as the CLI runs the demo
    policies = {p.kind: p for p in map(Policy.load, files)}
    assert set(policies) == {"stand", "walk"}
    rt = Runtime(policies, source=ShowScript.load("demo"), robot=robot)
    s = rt.run()
    assert not s.fell and [k for _, k in s.switches] == ["walk", "stand"]
    commanded, travelled = walked_distance(rt.log)
    assert commanded > 3.0 and travelled > 0.8 * commanded


def test_unknown_clip_in_a_show_is_an_error(robot, library):
    eng = an.AnimationEngine(library)
    with pytest.raises(an.AnimationError, match="unknown clip 'moonwalk'"):
        eng.trigger("moonwalk", 0.0)
    assert math.isfinite(an.Clip.load(an.ANIMATIONS_DIR / "wave.yaml").duration)


def test_walked_distance_compares_the_commanded_path_with_the_torso_travel():
    """The show check: 4 s at a commanded 0.3 m/s is 1.2 m of path; a torso that waddles
    (+-2.5 cm sideways at 1.4 Hz) along it travels 1.2 m, one that steps in place almost none."""
    from olaf.runtime.records import TickLog, walked_distance

    def log(speed_of_torso):
        L = TickLog()
        for i in range(300):  # 6 s at 50 Hz: 1 s standing, 4 s walking, 1 s standing
            t = i * 0.02
            walking = 1.0 <= t < 5.0
            L.time.append(t)
            L.mode.append("walk" if walking else "stand")
            L.command.append(np.array([0, 0, 0, 0.3 if walking else 0.0, 0, 0, np.nan]))
            x = speed_of_torso * min(max(t - 1.0, 0.0), 4.0)
            L.torso_pos.append(np.array([x, 0.025 * np.sin(2 * np.pi * 1.4 * t), 0.4]))
        return L

    commanded, travelled = walked_distance(log(0.3))
    assert commanded == pytest.approx(1.2, abs=0.01)
    assert travelled == pytest.approx(1.2, abs=0.05)
    commanded, travelled = walked_distance(log(0.0))
    assert commanded == pytest.approx(1.2, abs=0.01) and travelled < 0.15


def test_policies_trained_with_different_physics_cannot_share_the_world():
    """One C MuJoCo world runs one decimation and one set of solver limits: the stand and walk
    policies' tasks must agree on them (the runtime applies them to its model)."""
    import dataclasses

    from olaf.runtime.loop import physics_settings
    from olaf.runtime.policy import PolicyError
    from olaf.tasks import load_task

    stand, walk = load_task("olaf_stand"), load_task("olaf_walk")
    assert physics_settings({"stand": stand, "walk": walk}) is stand.sim
    other = dataclasses.replace(walk, sim=dataclasses.replace(walk.sim, solver_iterations=3))
    with pytest.raises(PolicyError, match="different physics"):
        physics_settings({"stand": stand, "walk": other})


def test_the_logged_references_computed_at_once_are_the_ones_of_each_tick(robot):
    """Learned policies do not read the reference, so the loop leaves each tick's to the log,
    which evaluates a run's in one batched call per generator: the same poses as one call per
    tick, through a switch from standing to walking."""
    from olaf.runtime.loop import Runtime
    from olaf.runtime.policy import shipped_onnx
    from olaf.runtime.records import PendingReference

    policies = {p.kind: p for p in map(Policy.load, shipped_onnx())}
    assert set(policies) == {"stand", "walk"}
    rt = Runtime(policies, source=ShowScript.load("demo"), robot=robot)
    s = rt.run(6.0)  # the demo switches to walking at 4.5 s
    assert [k for _, k in s.switches] == ["walk"]
    entries = rt.log.reference_q
    assert all(isinstance(e, PendingReference) for e in entries)
    assert {e.generator for e in entries} == set(rt.generators.values())
    batched = rt.log.arrays()["reference_q"]
    assert batched.shape == (len(entries), 15)
    for i in range(0, len(entries), 7):
        e = entries[i]
        one = e.generator(e.path_frame, e.command, e.phase).joint_pos[0].double().numpy()
        np.testing.assert_allclose(batched[i], one, atol=1e-6, rtol=0)

"""The batched MuJoCo-Warp simulator on Warp's CPU device: sim-to-sim against C MuJoCo, resets,
per-world fields, contact and impact accumulators, overflow and divergence detection."""

import copy

import mujoco
import numpy as np
import pytest
import torch
import warp as wp

from olaf.sim import SimulationOverflowError, Simulator, check_graph
from olaf.sim.native import NativeActuators


@pytest.fixture
def fresh_sim2(sim2):
    """sim2 standing in the stand keyframe with default fields; put back the same way after."""

    def restore():
        for name in sim2.field_names:
            sim2.reset_field_to_default(name, update_constants=False)
        sim2.update_constants()
        sim2.views.xfrc_applied.zero_()
        sim2.set_impact_dv_max(1.0)
        sim2.reset()

    restore()
    yield sim2
    restore()


def stand_targets(robot, n, offsets=None):
    q = torch.as_tensor(robot.default_joint_pos("backbone"), dtype=torch.float32).repeat(n, 1)
    return q if offsets is None else q + torch.as_tensor(offsets, dtype=torch.float32)


def posed_qpos(robot, **joints):
    q = robot.keyframe_qpos("stand")
    for name, value in joints.items():
        q[robot.model.joint(name).qposadr[0]] = value
    return torch.as_tensor(q, dtype=torch.float32)[None]


def test_views_are_zero_copy_and_graph_arrays_are_never_replaced(fresh_sim2):
    sim, d = fresh_sim2, fresh_sim2.data
    assert sim.views.qpos.data_ptr() == d.qpos.ptr
    assert sim.views.xfrc_applied.data_ptr() == d.xfrc_applied.ptr
    assert sim.get_field("body_mass").data_ptr() == sim.model.body_mass.ptr
    sim.views.qvel[1, 0] = 0.25
    assert d.qvel.numpy()[1, 0] == pytest.approx(0.25)
    arrays = [getattr(d, f) for f in ("qpos", "qvel", "ctrl", "xpos", "cvel", "xfrc_applied")]
    arrays += [getattr(sim.model, f) for f in sim.randomized_fields] + [sim.model.body_subtreemass]
    ptrs = [a.ptr for a in arrays]
    sim.step()
    sim.set_field("body_mass", [0], sim.field_default("body_mass") * 1.1)
    sim.reset([1])
    sim.step()
    names = ("qpos", "qvel", "ctrl", "xpos", "cvel", "xfrc_applied")
    now = [getattr(d, f) for f in names] + [getattr(sim.model, f) for f in sim.randomized_fields]
    assert [a.ptr for a in now + [sim.model.body_subtreemass]] == ptrs


def test_captured_step_matches_plain_launches_bitwise_on_cpu(fresh_sim2):
    report = check_graph(fresh_sim2, steps=2, q_target=stand_targets(fresh_sim2.robot, 2) + 0.05)
    assert all(diff == 0.0 for diff in report["max_abs_diff"].values()), report
    # its speed is a benchmark's claim (python -m olaf.bench.physics), not a timed test's


def test_inside_a_larger_capture_the_simulators_graphs_run_as_their_launches(fresh_sim2):
    """sim.recording (set by external_capture around an environment step's CUDA graph): the
    step and the constants update launch what their graphs hold, with the same result."""
    sim = fresh_sim2
    q = stand_targets(sim.robot, 2) + 0.05
    start = sim.save_state()
    sim.step(q)
    sim.update_constants()
    replayed = [x.clone() for x in sim.save_state()]
    sim.load_state(start)
    replays = []
    real = wp.capture_launch
    wp.capture_launch = lambda *a, **k: replays.append(a)
    try:
        sim.recording = True
        sim.step(q)
        sim.update_constants()
    finally:
        sim.recording, wp.capture_launch = False, real
    assert not replays, "a graph was replayed while recording"
    for a, b in zip(sim.save_state(), replayed, strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)


def test_one_second_of_standing_matches_c_mujoco(robot):
    """Same initial state and target sequence: C MuJoCo stepped from Python with the C
    backend's native pipeline (float64, ``NativeActuators``, as the runtime steps it) and
    MuJoCo-Warp on CPU (float32) stay within 1e-4 m / 1e-3 rad over 1 s.

    The only differences are round-off (float32 vs float64, ~1e-7) passed through the contact
    solver; standing under PD is stable, so they do not grow. Measured: ~1e-7 m, ~1e-6 rad. The
    bound is 1000x that and still 1/100 of the motion the targets cause (centimetres).
    """
    sim = Simulator(robot, 1, device="cpu")
    c_pipeline = NativeActuators(robot)
    m = c_pipeline.model
    data = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, data, m.key("stand").id)
    mujoco.mj_forward(m, data)
    c_pipeline.reset(data)
    q0 = robot.default_joint_pos("backbone")
    bend = np.array([0, 0, 1, 1, 1, 0] * 2 + [1, 1, 1], dtype=np.float64)  # pitch joints, neck
    start = data.qpos[:3].copy()
    err_pos = err_q = err_tau = err_temp = 0.0
    for n in range(50):  # 50 policy steps = 1 s
        target = (q0 + 0.1 * np.sin(2 * np.pi * n * sim.dt) * bend).astype(np.float32)
        c_pipeline.step(data, target)
        sim.step(torch.as_tensor(target)[None])
        q = sim.views.qpos[0].double().numpy()
        err_pos = max(err_pos, np.abs(q[:3] - data.qpos[:3]).max())
        err_q = max(err_q, np.abs(q[7:] - data.qpos[7:]).max())
        tau, temp = c_pipeline.torque[0].numpy(), c_pipeline.temperature[0].numpy()
        err_tau = max(err_tau, np.abs(sim.accum.torque[0].numpy() - tau).max())
        err_temp = max(err_temp, np.abs(sim.views.temperature[0].numpy() - temp).max())
    assert np.abs(data.qpos[:3] - start).max() > 1e-3  # the targets did move the robot
    assert data.qpos[2] > 0.3  # still standing
    assert err_pos < 1e-4 and err_q < 1e-3, (err_pos, err_q)
    assert err_tau < 0.05 and err_temp < 1e-3, (err_tau, err_temp)


def test_masked_reset_leaves_other_worlds_untouched(fresh_sim2, robot):
    sim = fresh_sim2
    targets = stand_targets(robot, 2, [[0.1] * 15, [-0.05] * 15])
    for _ in range(3):
        sim.step(targets)
    before = sim.save_state()
    world1 = [x[1].clone() for x in sim.save_state() if x.shape[:1] == (2,)]

    qpos = posed_qpos(robot, neck_pitch=-0.5)
    qpos[0, 2] += 0.01
    sim.reset([0], qpos, temperature=torch.full((1, 15), 60.0))
    after = [x[1] for x in sim.save_state() if x.shape[:1] == (2,)]
    assert all(torch.equal(a, b) for a, b in zip(world1, after, strict=True))
    assert torch.allclose(sim.views.qpos[0], qpos[0])
    assert torch.all(sim.views.temperature[0] == 60.0)
    assert torch.all(sim.views.qvel[0] == 0.0)
    neck = 12  # backbone index of neck_pitch: its held target and filter state are the new pose
    assert sim.views.q_target[0, neck] == pytest.approx(-0.5)
    assert sim.views.filtered_target[0, neck] == pytest.approx(-0.5)

    # World 1 goes on exactly as if nothing had happened to world 0.
    for _ in range(3):
        sim.step(targets)
    with_reset = sim.views.qpos[1].clone()
    sim.load_state(before)
    for _ in range(3):
        sim.step(targets)
    assert torch.equal(sim.views.qpos[1], with_reset)


def test_per_world_fields_differ_reset_to_default_and_do_not_compound(fresh_sim2, robot):
    sim = fresh_sim2
    m = robot.model
    ground_and_feet = [
        robot.floor_geom_id,
        *robot.foot_geom_ids("left"),
        *robot.foot_geom_ids("right"),
    ]
    sim.set_field("geom_friction", [0], torch.tensor([0.3, 0.02, 0.001]), ground_and_feet)
    sim.set_field("geom_friction", [1], torch.tensor([1.2, 0.02, 0.001]), ground_and_feet)
    torso = robot.body_id("torso")
    mass = sim.field_default("body_mass").clone()
    mass[torso] += 3.0
    sim.set_field("body_mass", [1], mass)
    sim.set_field("tau_max", [1], 1.0)
    sim.step()

    n = int(sim.views.nacon[0])
    friction = wp.to_torch(sim.data.contact.friction)[:n, 0]
    world = sim.views.contact_worldid[:n]
    assert torch.allclose(friction[world == 0], torch.tensor(0.3))
    assert torch.allclose(friction[world == 1], torch.tensor(1.2))
    # Derived constants recomputed per world, as C MuJoCo's mj_setConst does for that mass.
    subtree = wp.to_torch(sim.model.body_subtreemass)[:, torso]
    assert subtree[1] - subtree[0] == pytest.approx(3.0, abs=1e-4)
    assert subtree[0] == pytest.approx(m.body_subtreemass[torso], abs=1e-4)
    heavy = copy.copy(m)
    heavy.body_mass[torso] += 3.0
    mujoco.mj_setConst(heavy, mujoco.MjData(heavy))
    invweight = wp.to_torch(sim.model.dof_invweight0).double().numpy()
    np.testing.assert_allclose(invweight[1], heavy.dof_invweight0, rtol=1e-5, atol=1e-3)
    np.testing.assert_allclose(invweight[0], m.dof_invweight0, rtol=1e-5, atol=1e-3)
    assert np.abs(heavy.dof_invweight0 - m.dof_invweight0).max() > 0.1  # it did change
    assert sim.accum.torque[1].abs().max() <= 1.0 + 1e-6 < sim.accum.torque[0].abs().max()

    # Absolute values: setting the same value twice is not a second scaling.
    sim.set_field("dof_damping", [0, 1], sim.field_default("dof_damping") * 1.5)
    sim.set_field("dof_damping", [0, 1], sim.field_default("dof_damping") * 1.5)
    assert torch.allclose(sim.get_field("dof_damping"), sim.field_default("dof_damping") * 1.5)

    for name in ("geom_friction", "body_mass", "tau_max", "dof_damping"):
        sim.reset_field_to_default(name)
        assert torch.equal(
            sim.get_field(name), sim.field_default(name).expand_as(sim.get_field(name))
        )
    assert wp.to_torch(sim.model.body_subtreemass)[1, torso] == pytest.approx(
        m.body_subtreemass[torso], abs=1e-4
    )
    with pytest.raises(KeyError, match="randomized_fields"):
        sim.set_field("geom_size", [0], 0.1)


def test_heavier_torso_sags_more_under_the_same_pd(fresh_sim2, robot):
    sim = fresh_sim2
    mass = sim.field_default("body_mass").clone()
    mass[robot.body_id("torso")] += 4.0
    sim.set_field("body_mass", [1], mass)
    for _ in range(25):
        sim.step(stand_targets(robot, 2))
    z = sim.views.qpos[:, 2]
    assert z[1] < z[0] - 3e-4  # ~1 mm: the stiff PD carries 27 % more weight


def test_contact_flags_feet_ground_foot_foot_and_termination(fresh_sim2, robot):
    sim = fresh_sim2
    sim.step(stand_targets(robot, 2))
    assert sim.accum.foot_contact.all()  # standing: both feet on the ground in both worlds
    assert not sim.accum.foot_foot_contact.any() and not sim.accum.termination_contact.any()

    # World 0 lying on its back (torso shell on the floor), world 1 with the feet crossed.
    lying = posed_qpos(robot)
    lying[0, 2] = 0.05
    lying[0, 3:7] = torch.tensor([np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0])
    crossed = posed_qpos(robot, left_hip_roll=-0.6, right_hip_roll=-0.2)
    sim.reset([0, 1], torch.cat([lying, crossed]))
    sim.step()
    assert sim.accum.termination_contact.tolist() == [True, False]
    assert sim.accum.foot_foot_contact.tolist() == [False, True]


def test_foot_velocity_is_the_sole_site_velocity(fresh_sim2, robot):
    sim = fresh_sim2
    lift = torch.zeros(2, 15)
    lift[0, 2:5] = torch.tensor([-0.3, 0.6, -0.3])  # left hip, knee, ankle pitch: pull the foot up
    lift[1, 8:11] = torch.tensor([-0.3, 0.6, -0.3])
    for _ in range(3):
        sim.step(stand_targets(robot, 2) + lift)
    m = robot.model
    data = mujoco.MjData(m)
    vel = np.zeros(6)
    for w in range(2):
        data.qpos[:] = sim.views.qpos[w].double().numpy()
        data.qvel[:] = sim.views.qvel[w].double().numpy()
        mujoco.mj_forward(m, data)
        for f, site in enumerate(robot.foot_site_ids):
            mujoco.mj_objectVelocity(m, data, mujoco.mjtObj.mjOBJ_SITE, int(site), vel, 0)
            assert sim.accum.foot_vz[w, f].item() == pytest.approx(vel[5], abs=1e-4)
    assert sim.accum.foot_vz.abs().max() > 0.05  # the feet did move


def test_impact_accumulators_see_a_touchdown(fresh_sim2, robot):
    sim = fresh_sim2
    drop = posed_qpos(robot)
    drop[0, 2] += 0.03  # world 1 starts 3 cm up
    sim.reset([1], drop)
    sim.set_impact_dv_max(0.05)
    peak = torch.zeros(2, 2)
    clipped = torch.zeros(2, 2)
    for _ in range(10):
        sim.step(stand_targets(robot, 2))
        a = sim.accum
        assert torch.all(a.foot_dvz_sq_clipped <= a.foot_dvz_sq + 1e-9)
        assert torch.all(a.foot_dvz_sq_clipped <= 12 * 0.05**2 + 1e-6)
        peak = torch.maximum(peak, a.foot_dvz_sq)
        clipped = torch.maximum(clipped, a.foot_dvz_sq_clipped)
    assert peak[0].max() < 1e-3  # standing world: only settling (2e-5), no impacts
    assert peak[1].min() > 0.01  # both feet land at 0.77 m/s (the soft contact spreads the stop)
    assert clipped[1].min() < peak[1].min()  # the saturation bit


def test_external_push_moves_only_the_pushed_world(fresh_sim2, robot):
    sim = fresh_sim2
    torso = robot.body_id("torso")
    sim.set_external_wrench([torso], force=torch.tensor([[[100.0, 0.0, 0.0]]]), worlds=[1])
    for _ in range(5):  # 0.1 s, as BDX's large pushes
        sim.step(stand_targets(robot, 2))
    sim.set_external_wrench([torso], force=torch.zeros(1, 1, 3), worlds=[1])
    vx = sim.views.qvel[:, 0]
    assert vx[1] > 0.2 and abs(vx[0]) < 0.02


def test_show_functions_follow_their_servo_targets(fresh_sim2, robot):
    sim = fresh_sim2
    jaw = robot.groups["show"].index("jaw")
    sim.views.show_targets[1, jaw] = 0.3
    for _ in range(25):
        sim.step(stand_targets(robot, 2))
    q_jaw = sim.views.qpos[:, robot.qpos_ids(["jaw"])[0]]
    assert abs(q_jaw[0]) < 0.02 and q_jaw[1] == pytest.approx(0.3, abs=0.05)


@pytest.mark.parametrize("bad", [float("nan"), 1.0e5])
def test_diverged_world_is_flagged_with_its_step_and_others_run_on(fresh_sim2, robot, bad):
    sim = fresh_sim2
    sim.step()
    step = int(sim.views.step_count[0])
    sim.views.qvel[1, 8] = bad
    sim.step()
    sim.step()
    assert sim.check().tolist() == [False, True]
    assert sim.diverged_report() == [(1, step)]
    assert torch.isfinite(sim.views.qpos[0]).all() and sim.views.qpos[0, 2] > 0.35
    sim.reset([1])
    assert not sim.views.diverged.any()
    sim.step()
    assert not sim.check().any()


@pytest.mark.parametrize("setting", ["nconmax", "njmax"])
def test_too_small_buffers_raise_naming_the_setting(robot, setting):
    sim = Simulator(robot, 2, device="cpu", **{setting: 4 if setting == "nconmax" else 30})
    sim.step()
    with pytest.raises(SimulationOverflowError, match=f"raise {setting}"):
        sim.check()
    sim.check_every = 1
    with pytest.raises(SimulationOverflowError):
        sim.step()  # the periodic check in step fires without being asked

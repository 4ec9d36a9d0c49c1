"""The Olaf model has the paper's morphology ("Mechatronic Design") and stands under PD."""

import mujoco
import numpy as np
import pytest

from olaf.robot import GROUPS, hold_stand_under_pd, load_robot, standing_height

PAPER_MASS_KG = 14.9
PAPER_HEIGHT_M = 0.887


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _stand_data(robot, key="stand"):
    m = robot.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(key).id)
    mujoco.mj_forward(m, d)
    return d


def test_25_actuated_dof_in_the_papers_groups(robot):
    # 6 per leg, 2 per shoulder, 3 neck, 1 jaw, 1 eyebrow, 4 eyes.
    assert robot.model.nu == 25
    assert len(robot.joint_names) == 25
    assert robot.model.nq == 7 + 25 and robot.model.nv == 6 + 25
    assert len(GROUPS["left_leg"]) == len(GROUPS["right_leg"]) == 6
    assert GROUPS["neck"] == ("neck_pitch", "neck_yaw", "neck_roll")
    assert len(GROUPS["arms"]) == 4
    face = set(GROUPS["face"])
    assert face == {"jaw", "eyebrow", "left_eye_yaw", "right_eye_yaw", "eye_pitch", "eyelid"}
    assert len(GROUPS["backbone"]) == 15 and len(GROUPS["show"]) == 10
    # Actuator order is backbone then show functions, each named after its joint.
    assert robot.joint_names == GROUPS["backbone"] + GROUPS["show"]
    assert list(robot.actuator_ids("backbone")) == list(range(15))


def test_index_maps_are_read_by_name(robot):
    m = robot.model
    for name, q, v in zip(GROUPS["all"], robot.qpos_ids("all"), robot.dof_ids("all"), strict=True):
        assert m.jnt_qposadr[m.joint(name).id] == q
        assert m.jnt_dofadr[m.joint(name).id] == v
    with pytest.raises(KeyError, match="unknown joint group"):
        robot.qpos_ids("tail")


def test_bodies_for_terminations_and_contacts_exist(robot):
    for b in ("torso", "head", "left_thigh", "right_thigh", "left_arm", "right_arm"):
        assert b in [robot.model.body(i).name for i in robot.termination_body_ids]
    assert len(robot.termination_geom_ids) >= 6
    # Each foot has heel and toe spheres for the heel-toe roll.
    for side in ("left", "right"):
        assert len(robot.foot_geom_ids(side)) == 4


def test_total_mass_is_the_papers(robot):
    assert robot.total_mass == pytest.approx(PAPER_MASS_KG, abs=0.1)


def test_standing_height_is_the_papers(robot):
    assert standing_height(robot, "stand") == pytest.approx(PAPER_HEIGHT_M, abs=0.01)


def test_feet_stand_flat_on_the_ground(robot):
    m = robot.model
    d = _stand_data(robot)
    for side in ("left", "right"):
        g = robot.foot_geom_ids(side)
        bottoms = d.geom_xpos[g, 2] - m.geom_size[g, 0]
        np.testing.assert_allclose(bottoms, 0.0, atol=1e-3)


def test_legs_are_identical_not_mirrored(robot):
    """Same link masses, offsets and joint ranges; the right leg is the left turned 180 degrees."""
    m = robot.model
    chain = ("hip_yaw_link", "hip_roll_link", "thigh", "shin", "ankle_link", "foot")
    for link in chain:
        lb, rb = m.body(f"left_{link}"), m.body(f"right_{link}")
        assert lb.mass[0] == pytest.approx(rb.mass[0])
        np.testing.assert_allclose(np.sort(lb.inertia), np.sort(rb.inertia), atol=1e-9)
        if link != "hip_yaw_link":
            np.testing.assert_allclose(lb.pos, rb.pos, atol=1e-12)
            np.testing.assert_allclose(lb.quat, rb.quat, atol=1e-12)
    np.testing.assert_allclose(robot.joint_range("left_leg"), robot.joint_range("right_leg"))
    np.testing.assert_allclose(
        robot.default_joint_pos("left_leg"), robot.default_joint_pos("right_leg")
    )
    # The two hip-yaw bodies differ by a half turn about z.
    ql = m.body("left_hip_yaw_link").quat
    qr = m.body("right_hip_yaw_link").quat
    rel = np.zeros(4)
    mujoco.mju_mulQuat(rel, qr, np.array([ql[0], -ql[1], -ql[2], -ql[3]]))
    np.testing.assert_allclose(np.abs(rel), [0, 0, 0, 1], atol=1e-9)


def test_left_knee_bends_forward_and_right_knee_backward(robot):
    d = _stand_data(robot)
    m = robot.model
    for side, sign in (("left", 1), ("right", -1)):
        hip = d.xpos[m.body(f"{side}_thigh").id]
        knee = d.xpos[m.body(f"{side}_shin").id]
        ankle = d.xpos[m.body(f"{side}_ankle_link").id]
        # the knee sits ahead (left) or behind (right) of the hip-ankle line
        assert sign * (knee[0] - 0.5 * (hip[0] + ankle[0])) > 0.03
    # and the left hip-roll actuator faces the rear, the right one the front
    assert d.geom_xpos[m.geom("left_hip_roll_motor").id][0] < -0.02
    assert d.geom_xpos[m.geom("right_hip_roll_motor").id][0] > 0.02


def test_both_feet_face_forward(robot):
    d = _stand_data(robot)
    for site in robot.foot_site_ids:
        x_axis = d.site_xmat[site].reshape(3, 3)[:, 0]
        np.testing.assert_allclose(x_axis, [1, 0, 0], atol=1e-9)


def test_feet_can_touch_each_other_and_the_ground(robot):
    m = robot.model
    floor = robot.floor_geom_id
    for gl in robot.foot_geom_ids("left"):
        for gr in robot.foot_geom_ids("right"):
            assert (m.geom_contype[gl] & m.geom_conaffinity[gr]) or (
                m.geom_contype[gr] & m.geom_conaffinity[gl]
            )
        assert m.geom_contype[gl] & m.geom_conaffinity[floor]
    # Body shells reach the ground (terminations) but never each other.
    for g in robot.termination_geom_ids:
        assert m.geom_contype[g] & m.geom_conaffinity[floor]
        assert m.geom_conaffinity[g] == 0


def test_look_up_needs_2_to_3p5_Nm_at_neck_pitch_from_gravity(robot):
    """The paper's thermal experiment: the head held looking up heats neck pitch to 100 degC
    within 40 s without the thermal reward, which takes a few N m through beta tau^2."""
    d = _stand_data(robot, "look_up")
    dof = robot.dof_ids(["neck_pitch"])[0]
    tau_gravity = d.qfrc_bias[dof]  # qvel = 0: bias force is gravity alone
    assert 2.0 <= abs(tau_gravity) <= 3.5
    # With the paper's Table I coefficients, holding it from 44 degC reaches 100 degC in < 40 s.
    p = robot.actuator_params(["neck_pitch"])
    a, b, t_amb = p["thermal_alpha"][0], p["thermal_beta"][0], p["thermal_T_ambient"][0]
    t_eq = t_amb + b * tau_gravity**2 / a
    assert t_eq > 100.0
    t_100 = -np.log((t_eq - 100.0) / (t_eq - t_amb)) / a
    assert t_100 < 40.0


def test_neck_thermal_parameters_are_table_I(robot):
    p = robot.actuator_params("neck")
    np.testing.assert_allclose(p["thermal_alpha"], 0.038)
    np.testing.assert_allclose(p["thermal_beta"], 0.377)
    np.testing.assert_allclose(p["thermal_T_ambient"], 43.94)


def test_params_file_values_reach_the_compiled_model(robot):
    m = robot.model
    p = robot.actuator_params("all")
    dofs = robot.dof_ids("all")
    np.testing.assert_allclose(m.dof_armature[dofs], p["armature"])
    np.testing.assert_allclose(m.dof_damping[dofs], p["damping"])
    np.testing.assert_allclose(m.dof_frictionloss[dofs], p["frictionloss"])
    bb = robot.actuator_ids("backbone")
    np.testing.assert_allclose(m.actuator_ctrlrange[bb, 1], p["tau_max"][:15])
    show = robot.actuator_ids("show")
    np.testing.assert_allclose(m.actuator_gainprm[show, 0], p["kp"][15:])
    np.testing.assert_allclose(m.actuator_forcerange[show, 1], p["tau_max"][15:])


def _pd_torque(robot, qpos, qvel):
    p = robot.actuator_params("backbone")
    q0 = robot.default_joint_pos("backbone")
    tau = p["kp"] * (q0 - qpos[..., robot.qpos_ids("backbone")])
    tau -= p["kd"] * qvel[..., robot.dof_ids("backbone")]
    return np.clip(tau, -p["tau_max"], p["tau_max"])


def test_pd_holds_stand_for_3s_in_c_mujoco(robot):
    res = hold_stand_under_pd(robot, seconds=3.0)
    assert res["max_height_change_m"] < 0.02
    assert res["final_tilt_deg"] < 10.0


def test_pd_holds_stand_for_3s_on_mujoco_warp_cpu_with_2_worlds(robot):
    import mujoco_warp as mjw
    import warp as wp

    m = robot.model
    d = _stand_data(robot)
    with wp.ScopedDevice("cpu"):
        mw = mjw.put_model(m)
        dw = mjw.put_data(m, d, nworld=2, nconmax=32, njmax=96)
        qpos, qvel, ctrl = (wp.to_torch(a) for a in (dw.qpos, dw.qvel, dw.ctrl))
        ctrl[:, robot.actuator_ids("show")] = 0.0
        z0 = qpos[:, 2].clone().numpy()
        worst = np.zeros(2)
        bb = robot.actuator_ids("backbone")
        for _ in range(int(3.0 / m.opt.timestep)):
            ctrl[:, bb] = ctrl.new_tensor(_pd_torque(robot, qpos.numpy(), qvel.numpy()))
            mjw.step(mw, dw)
            worst = np.maximum(worst, np.abs(qpos[:, 2].numpy() - z0))
    assert np.all(worst < 0.02), worst
    assert np.all(np.isfinite(qpos.numpy()))


def test_foot_sphere_names_say_where_they_sit(robot):
    """heel behind toe, inner sphere nearer the robot's midline, on both (turned) feet."""
    d = _stand_data(robot)
    m = robot.model
    for side in ("left", "right"):
        pos = {
            n: d.geom_xpos[m.geom(f"{side}_{n}").id]
            for n in ("heel_in", "heel_out", "toe_in", "toe_out")
        }
        assert pos["heel_in"][0] < pos["toe_in"][0] and pos["heel_out"][0] < pos["toe_out"][0]
        assert abs(pos["heel_in"][1]) < abs(pos["heel_out"][1])
        assert abs(pos["toe_in"][1]) < abs(pos["toe_out"][1])


def _drop_feet(robot, height: float, seconds: float = 0.5):
    """The robot let go ``height`` above its stand pose, PD holding the pose, one 600 Hz physics
    step at a time (C MuJoCo, the task's actuator pipeline): the lower sole's height and the
    soles' vertical speeds after each step."""
    import torch

    from olaf.sim.mujoco_sim import MujocoSimulator

    sim = MujocoSimulator(robot, 1, threads=1, decimation=1)
    qpos = torch.tensor(sim.init_qpos, dtype=torch.float32)[None].clone()
    qpos[0, 2] += height
    sim.reset(None, qpos=qpos)
    target = sim.views.q_target.clone()
    z, vz = [], []
    for _ in range(round(seconds / sim.physics_dt)):
        sim.step(target)
        z.append(sim.views.site_xpos[0, robot.foot_site_ids, 2].min().item())
        vz.append(sim.accum.foot_vz[0].min().item())
    return np.array(z), np.array(vz), sim.physics_dt


def test_foam_feet_dropped_3cm_stop_within_10ms_sink_a_few_mm_and_do_not_bounce(robot):
    """The foot snowballs are foam on a hard floor: a touchdown at 0.77 m/s is taken up within
    a few physics steps, not spread over MuJoCo's default 20 ms, so that the impact term sees a
    velocity change its saturation (a_max dt = 0.167 m/s per step) can bind."""
    z, vz, dt = _drop_feet(robot, 0.03)
    rest = z[-30:].mean()
    dv = np.diff(vz)
    touchdown = int(np.argmax(dv > 0.05))  # the first step the fall is braked
    assert vz[touchdown] < -0.6  # it arrives at about sqrt(2 g h)
    stopped = touchdown + int(np.argmax(np.abs(vz[touchdown:]) < 0.05))
    assert (stopped - touchdown) * dt <= 0.010
    assert rest - z.min() < 0.004  # the foam's compression
    assert z[touchdown + 1 :].max() - rest < 1e-3  # no bounce
    assert dv.max() > 100.0 * dt  # a single step's velocity change beyond the term's a_max dt

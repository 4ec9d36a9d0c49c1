"""Animation references (paper, "Animation Reference"): path frame, balance model, heel-toe gait,
IK on the asymmetric legs, the cached library and the batched generator f(p_PF, g, phi)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import torch

from olaf.bench.generator import bench_generator
from olaf.kinds import build_generator
from olaf.reference import (
    GridInterpolator,
    build_library,
    cache_file,
    lipm,
    load_library,
    load_reference_params,
    metrics,
)
from olaf.reference import path_frame as pf
from olaf.reference.gait import LEFT, RIGHT, WalkCycle, foot_geometry
from olaf.reference.library import library_key
from olaf.reference.walk_solve import solve_walk_command, support_margins, walk_qacc
from olaf.rotations import quat_conj, quat_from_rpy, quat_mul, quat_to_rotvec

# Walking: a small grid with the extreme commands (corners) and zero (the real one is 5 x 5 x 5).
# Standing: the real grid (cheap).
SMALL = [
    "walk.vx=[-0.2, 0.0, 0.4]",
    "walk.vy=[-0.15, 0.0, 0.15]",
    "walk.yaw_rate=[-0.8, 0.0, 0.8]",
]
TINY = [
    "walk.vx=[0.0, 0.4]",
    "walk.vy=[-0.15, 0.15]",
    "walk.yaw_rate=[0.0, 0.8]",
    "walk.n_phase=12",
    "stand.roll=[0.0, 0.12]",
    "stand.pitch=[0.0, 0.25]",
    "stand.yaw=[0.0, 0.35]",
    "stand.height=[0.37, 0.40]",
]


@pytest.fixture(scope="session")
def params():
    return load_reference_params(overrides=SMALL)


@pytest.fixture(scope="session")
def library(robot, params, tmp_path_factory):
    return load_library(
        robot, params, cache_dir=tmp_path_factory.mktemp("ref_cache"), progress=False
    )


@pytest.fixture(scope="session")
def walk_gen(robot, library):
    return build_generator(robot, "walk", library=library)


@pytest.fixture(scope="session")
def stand_gen(robot, library):
    return build_generator(robot, "stand", library=library)


@pytest.fixture(scope="session")
def foot(robot):
    return foot_geometry(robot)


def commands(params):
    w = params.walk
    return [(a, b, c) for a in w.vx for b in w.vy for c in w.yaw_rate]


def walk_rollout(gen, command, n_per_node=1, cycles=1.0, frame0=(0.3, -0.2, 0.7)):
    """The online reference along a cycle: the path frame integrates the command while the phase
    advances, as in the environment. Returns (reference, phases, frames)."""
    n = int(round(gen.library.n_phase * n_per_node * cycles))
    dt = gen.period / (gen.library.n_phase * n_per_node)
    frame = torch.tensor([frame0], dtype=torch.float32)
    v = torch.tensor([command], dtype=torch.float32)
    frames = []
    for _ in range(n):
        frames.append(frame)
        frame = pf.integrate_walking(frame, v, dt)
    frames = torch.cat(frames)
    phase = torch.arange(n, dtype=torch.float32) / (gen.library.n_phase * n_per_node)
    g = torch.zeros(n, 6)
    g[:, 3:6] = v
    return gen(frames, g, phase), phase, frames


def to_qpos(robot, ref) -> np.ndarray:
    """Full MuJoCo qpos (N, nq) of the robot on a world-frame reference."""
    n = ref.joint_pos.shape[0]
    q = np.tile(robot.keyframe_qpos("stand"), (n, 1))
    q[:, 0:3] = ref.torso_pos_w.double().numpy()
    q[:, 3:7] = ref.torso_quat_w.double().numpy()
    q[:, robot.qpos_ids("backbone")] = ref.joint_pos.double().numpy()
    return q


def site_poses(robot, qpos):
    m, d = robot.model, mujoco.MjData(robot.model)
    pos, rot, com = [], [], []
    for q in qpos:
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        pos.append(d.site_xpos[robot.foot_site_ids].copy())
        rot.append(d.site_xmat[robot.foot_site_ids].reshape(2, 3, 3).copy())
        com.append(d.subtree_com[robot.body_id("torso")].copy())
    return np.array(pos), np.array(rot), np.array(com)


# --- path frame ---------------------------------------------------------------------------------


def test_walking_path_frame_integrates_the_commanded_velocity():
    v = torch.tensor([[0.3, -0.1, 0.6], [0.2, 0.1, 0.0], [0.0, 0.0, -0.8]])
    start = torch.tensor([[0.5, 1.0, 0.3], [0.0, 0.0, -2.0], [1.0, -1.0, 3.0]], dtype=torch.float64)
    frame = start.clone()
    for _ in range(50):
        frame = pf.integrate_walking(frame, v.double(), 0.02)
    one_step = pf.integrate_walking(start, v.double(), 1.0)
    torch.testing.assert_close(frame, one_step)  # exact arc: independent of the step size
    # closed form: a circular arc of radius |v| / w (a straight line when w = 0)
    for i in range(3):
        vx, vy, w = v[i].double().tolist()
        x0, y0, psi = start[i].tolist()
        if abs(w) < 1e-9:
            d = np.array([vx, vy])
        else:
            d = (
                np.array(
                    [np.sin(w) * vx - (1 - np.cos(w)) * vy, (1 - np.cos(w)) * vx + np.sin(w) * vy]
                )
                / w
            )
        c, s = math.cos(psi), math.sin(psi)
        expect = [x0 + c * d[0] - s * d[1], y0 + s * d[0] + c * d[1]]
        np.testing.assert_allclose(frame[i, :2].numpy(), expect, atol=1e-9)
        assert abs(float(pf.wrap_angle(frame[i, 2] - (psi + w)))) < 1e-9


def test_standing_path_frame_converges_smoothly_to_the_feet(robot):
    p = load_reference_params().path_frame
    n = 4
    feet = torch.tensor([[0.4, 0.29, 0.0], [0.4, 0.11, 0.0]]).expand(n, 2, 3)
    yaw = torch.tensor([0.5, 0.7])  # mean heading 0.6
    feet_quat = torch.stack([torch.cos(yaw / 2), 0 * yaw, 0 * yaw, torch.sin(yaw / 2)], -1).expand(
        n, 2, 4
    )
    frame = torch.tensor([[0.3, 0.1, 0.4], [0.5, 0.3, 0.8], [0.35, 0.2, 0.6], [0.45, 0.15, 0.5]])
    torso_pos, torso_quat = torch.tensor([[0.4, 0.2, 0.4]]).expand(n, 3), feet_quat[:, 0]
    dist = []
    dt, steps = 0.02, 250  # 5 time constants
    for _ in range(steps):
        frame = pf.step_path_frame(frame, torch.zeros(n, dtype=torch.bool), torch.zeros(n, 3), feet,
                                   feet_quat, torso_pos, torso_quat, dt, p)  # fmt: skip
        err = torch.cat(
            [frame[:, :2] - torch.tensor([0.4, 0.2]), pf.wrap_angle(frame[:, 2:] - 0.6)], 1
        )
        dist.append(err.norm(dim=1))
    dist = torch.stack(dist)
    assert (dist[1:] <= dist[:-1] + 1e-7).all(), "converges monotonically (no overshoot)"
    assert (dist[-1] < 0.01 * dist[0].clamp_min(1e-3) + 1e-4).all()
    # one time constant: 1 - 1/e of the way
    i = int(round(p.time_constant / dt)) - 1
    np.testing.assert_allclose((dist[i] / dist[0]).numpy(), math.exp(-1), rtol=0.03)


def test_path_frame_is_clamped_to_the_torso(robot):
    p = load_reference_params().path_frame
    torso_xy = torch.tensor([[1.0, 2.0], [0.0, 0.0], [0.0, 0.0]])
    torso_yaw = torch.tensor([0.2, 3.0, -1.0])
    frame = torch.tensor([[2.0, 2.0, 0.2], [0.1, 0.05, -2.0], [0.0, 0.1, -1.1]])
    out = pf.clamp_to_torso(frame, torso_xy, torso_yaw, p.max_distance, p.max_yaw)
    d = (out[:, :2] - torso_xy).norm(dim=1)
    dyaw = pf.wrap_angle(out[:, 2] - torso_yaw).abs()
    assert abs(float(d[0]) - p.max_distance) < 1e-6  # too far: projected onto the bound
    assert abs(float(dyaw[1]) - p.max_yaw) < 1e-6  # heading across the +-pi seam, clamped
    torch.testing.assert_close(out[2], frame[2])  # within bounds: untouched
    # walking frames that run away from a robot that does not move stay on the bound
    n = 2
    state = torch.zeros(n, 3)
    for _ in range(200):
        still = torch.zeros(n, 3)  # torso (and feet) at the origin, facing +x
        ident = torch.tensor([1.0, 0, 0, 0]).expand(n, 4)
        v = torch.tensor([[0.4, 0.0, 0.8]] * n)
        walking = torch.ones(n, dtype=torch.bool)
        state = pf.step_path_frame(
            state,
            walking,
            v,
            still[:, None].expand(n, 2, 3),
            ident[:, None].expand(n, 2, 4),
            still,
            ident,
            0.02,
            p,
        )
        assert (state[:, :2].norm(dim=1) <= p.max_distance + 1e-6).all()
        assert (state[:, 2].abs() <= p.max_yaw + 1e-6).all()
    assert (state[:, :2].norm(dim=1) > p.max_distance - 1e-3).all()


def test_path_frame_relative_quantities_round_trip():
    torch.manual_seed(0)
    n = 16
    frame = torch.randn(n, 3, dtype=torch.float64)
    pos, vec = torch.randn(n, 3, dtype=torch.float64), torch.randn(n, 3, dtype=torch.float64)
    quat = torch.nn.functional.normalize(torch.randn(n, 4, dtype=torch.float64), dim=1)
    rel = pf.torso_in_path_frame(frame, pos, quat, vec, vec)
    torch.testing.assert_close(pf.pos_to_world(frame, rel["pos"]), pos)
    torch.testing.assert_close(pf.vec_to_world(frame, rel["lin_vel"]), vec)
    torch.testing.assert_close(pf.quat_to_world(frame, rel["quat"]), quat)
    assert torch.allclose(rel["pos"][:, 2], pos[:, 2])  # heights are not rotated
    torch.testing.assert_close(rel["lin_vel"].norm(dim=1), vec.norm(dim=1))


def test_a_point_ahead_and_left_of_a_turned_frame_is_ahead_in_it():
    """A frame at (1, 0) facing +y (yaw pi/2): the world point (1, 1, 0.4) is 1 m ahead of it,
    a world +y velocity is its forward velocity, and its own heading is no rotation in it."""
    frame = torch.tensor([[1.0, 0.0, math.pi / 2]], dtype=torch.float64)
    pos = torch.tensor([[1.0, 1.0, 0.4]], dtype=torch.float64)
    vel = torch.tensor([[0.0, 0.3, 0.0]], dtype=torch.float64)
    facing = torch.tensor([[math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]])
    rel = pf.torso_in_path_frame(frame, pos, facing.double(), vel, vel)
    torch.testing.assert_close(rel["pos"], torch.tensor([[1.0, 0.0, 0.4]], dtype=torch.float64))
    torch.testing.assert_close(rel["lin_vel"], torch.tensor([[0.3, 0.0, 0.0]], dtype=torch.float64))
    identity = torch.tensor([[1.0, 0.0, 0.0, 0.0]], dtype=torch.float64)
    torch.testing.assert_close(rel["quat"].abs(), identity)


# --- balance model ------------------------------------------------------------------------------


def test_periodic_lipm_zmp_equals_the_reference(params, foot):
    cycle = WalkCycle(params.walk, foot, (0.3, 0.1, 0.6))  # with the height bob and turning
    h = cycle.com_height(cycle.lipm_t) / (lipm.GRAVITY + cycle.com_height(cycle.lipm_t, 2))
    c = cycle.com_series(cycle.lipm_t)
    zmp = lipm.zmp_of(c, h, cycle.T, cycle.wz, cycle.v)
    assert np.abs(zmp - cycle.zmp_ref_p).max() < 1e-4
    assert np.abs(c - cycle.zmp_ref_p).max() > 0.01  # and the CoM is not the ZMP


@pytest.mark.parametrize("command", [(0.3, 0.0, 0.0), (0.2, 0.1, 0.6)])
def test_preview_control_settles_on_the_periodic_lipm_cycle(params, foot, command):
    """Kajita's preview controller run over several cycles converges to the periodic solution
    the generator uses (constant height, so the two models agree)."""
    from olaf.reference.params import replace

    p = replace(params, walk={"bob": 0.0})
    cycle = WalkCycle(p.walk, foot, command)
    dt, cycles = 0.005, 9
    t = np.arange(int(round(cycles * cycle.T / dt))) * dt
    com, zmp = lipm.preview_control(cycle.zmp_reference(t), dt, p.walk.com_height, preview_time=1.6)
    # the sixth cycle: transients from the start at rest have died out, and the reference's end
    # (it stops after nine cycles) is beyond the 1.6 s preview
    last = (t >= 5 * cycle.T) & (t < 6 * cycle.T)
    err = np.linalg.norm(com[last] - cycle.com_world(t[last])[:, :2], axis=1)
    assert err.max() < 1e-3  # measured: 0.1-0.2 mm
    assert np.linalg.norm(zmp[last] - cycle.zmp_reference(t[last]), axis=1).max() < 0.01


# --- the heel-toe gait --------------------------------------------------------------------------


def test_heel_toe_cycle_strikes_toe_up_rolls_and_lifts_off_heel_up(params, foot):
    w = params.walk
    c = WalkCycle(w, foot, (0.4, 0.0, 0.0))
    left = c.foot_state(
        LEFT, np.array([0.0, 0.3 * c.T, c.T_stance - 1e-9, c.T_stance + 0.3 * c.T_swing])
    )
    assert left["pitch"][0] == pytest.approx(-w.heel_strike_angle)  # heel strike, toe up
    assert left["pitch"][1] == 0.0  # flat in mid stance
    assert left["pitch"][2] == pytest.approx(w.toe_off_angle)  # toe-off, heel up
    assert left["pitch"][3] > w.toe_off_angle  # the heel keeps rising after lift-off
    assert list(left["contact"]) == [True, True, True, False]
    # while rolling, the pivot spheres stay on the ground (no sinking, no hopping)
    t = np.linspace(0, c.T_stance - 1e-9, 300)
    lowest = c.sphere_centres(LEFT, t)[..., 2].min(1) - foot.radius
    assert np.abs(lowest).max() < 1e-9
    back = WalkCycle(w, foot, (-0.2, 0.0, 0.0)).foot_state(LEFT, np.array([0.0, c.T_stance - 1e-9]))
    assert back["pitch"][0] > 0 and back["pitch"][1] < 0  # backward: toe strike, heel-off last
    place = WalkCycle(w, foot, (0.0, 0.0, 0.0)).foot_state(LEFT, np.linspace(0, c.T, 100))
    assert np.abs(place["pitch"]).max() < 1e-12  # stepping in place is flat-footed


def test_flat_foot_ablation_turns_heel_toe_off(params, foot):
    from olaf.reference.params import replace

    flat = replace(params, walk={"heel_toe": False})
    assert flat.generator_hash() != params.generator_hash()  # its own cache
    c = WalkCycle(flat.walk, foot, (0.4, 0.1, 0.4))
    t = np.linspace(0, c.T, 400)
    for side in (LEFT, RIGHT):
        assert np.abs(c.foot_state(side, t)["pitch"]).max() < 1e-12


def test_contact_timing_alternates_with_double_support(params, foot):
    c = WalkCycle(params.walk, foot, (0.2, 0.0, 0.0))
    t = np.linspace(0, c.T, 720, endpoint=False)
    cl, cr = c.foot_state(LEFT, t)["contact"], c.foot_state(RIGHT, t)["contact"]
    assert cl[0] and cr[360]  # left strikes at phi = 0, right at phi = 0.5
    both = (cl & cr).mean()
    assert both == pytest.approx(
        params.walk.double_support, abs=0.01
    )  # two double supports per cycle
    assert (cl | cr).all()  # a foot is always down (walking, not running)


# --- the solved library (whole-body IK on the MuJoCo model) -------------------------------------


def library_world_qpos(robot, library, foot, index):
    """World qpos of one grid command's samples, rebuilt from the cached path-frame fields."""
    i, j, k = index
    w = library.walk
    cmd = tuple(float(library.walk_axes[a][b]) for a, b in enumerate(index))
    cycle = WalkCycle(library.params.walk, foot, cmd)
    n = library.n_phase
    t = np.arange(n) * cycle.T / n
    pos, yaw = cycle.path_pose(t)
    c, s = np.cos(yaw), np.sin(yaw)
    p = w["torso_pos"][i, j, k]
    q = np.tile(robot.keyframe_qpos("stand"), (n, 1))
    q[:, 0] = pos[:, 0] + c * p[:, 0] - s * p[:, 1]
    q[:, 1] = pos[:, 1] + s * p[:, 0] + c * p[:, 1]
    q[:, 2] = p[:, 2]
    qz = np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], 1)
    q[:, 3:7] = quat_mul(torch.tensor(qz), torch.tensor(w["torso_quat"][i, j, k])).numpy()
    q[:, robot.qpos_ids("legs")] = w["leg_pos"][i, j, k]
    return q, cycle, t


def metrics_to_path(cycle, t, p_world):
    pos, yaw = cycle.path_pose(t)
    c, s = np.cos(yaw), np.sin(yaw)
    dx, dy = p_world[:, 0] - pos[:, 0], p_world[:, 1] - pos[:, 1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, p_world[:, 2]], 1)


def test_ik_reproduces_the_foot_poses_within_2mm_and_1deg(robot, library, foot, params):
    worst_pos = worst_rot = 0.0
    for index in np.ndindex(library.walk["leg_pos"].shape[:3]):
        q, cycle, t = library_world_qpos(robot, library, foot, index)
        target = cycle.targets(t)
        pos, rot, com = site_poses(robot, q)
        worst_pos = max(worst_pos, np.linalg.norm(pos - target["foot_pos"], axis=-1).max())
        rel = np.einsum("nsji,nsjk->nsik", rot, target["foot_rot"])
        angle = np.arccos(np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1))
        worst_rot = max(worst_rot, angle.max())
        # and the whole-body CoM is where the (dynamics-filtered) balance model put it
        i, j, k = index
        planned = library.walk["com"][i, j, k]
        com_p = metrics_to_path(cycle, t, com)
        assert np.linalg.norm(com_p - planned, axis=1).max() < 1e-4
    assert worst_pos < 2e-3 and np.degrees(worst_rot) < 1.0, (worst_pos, np.degrees(worst_rot))


def test_legs_respect_limits_and_keep_their_knee_directions(robot, library):
    lo, hi = robot.joint_range("legs").T
    q = library.walk["leg_pos"].reshape(-1, 12)
    assert (q >= lo - 1e-9).all() and (q <= hi + 1e-9).all()
    qs = library.stand["leg_pos"].reshape(-1, 12)
    assert (qs >= lo - 1e-9).all() and (qs <= hi + 1e-9).all()
    # identical legs, not mirrored: the left knee points forward, the right knee backward
    m, d = robot.model, mujoco.MjData(robot.model)
    for leg in (q[::97], qs[::5]):
        for row in leg:
            qpos = robot.keyframe_qpos("stand")
            qpos[robot.qpos_ids("legs")] = row
            d.qpos[:] = qpos
            mujoco.mj_kinematics(m, d)
            R = d.xmat[robot.body_id("torso")].reshape(3, 3)

            def rel(body, s, R=R):
                return R.T @ (
                    d.xpos[robot.body_id(f"{s}_{body}")] - d.xpos[robot.body_id(f"{s}_thigh")]
                )

            knee = {s: rel("shin", s) for s in ("left", "right")}
            ankle = {s: rel("ankle_link", s) for s in ("left", "right")}
            # the knee lies ahead of (left) / behind (right) the hip-ankle line
            assert knee["left"][0] > 0.5 * ankle["left"][0]
            assert knee["right"][0] < 0.5 * ankle["right"][0]


def test_multibody_zmp_stays_inside_the_support_polygon(robot, library, foot):
    """The reference is one a balancing robot can follow: the ZMP of the full multibody motion
    (mj_inverse) stays inside the feet's support polygon over the whole cycle, for every command."""
    stats = library.stats["walk"]
    assert stats["zmp_margin"].min() > 0.005  # at the samples, multibody (generation-time)
    assert stats["zmp_margin_dense"].min() > 0.005  # 200 per cycle
    # recomputed here from the cached reference for two demanding commands
    for index in [(2, 0, 2), (0, 2, 0)]:
        q, cycle, t = library_world_qpos(robot, library, foot, index)
        dt = t[1] - t[0]
        qd = np.zeros((len(t), robot.model.nv))
        i, j, k = index
        _, yaw = cycle.path_pose(t)
        lin = library.walk["torso_lin_vel"][i, j, k]
        ang = library.walk["torso_ang_vel"][i, j, k]
        qd[:, 0] = np.cos(yaw) * lin[:, 0] - np.sin(yaw) * lin[:, 1]
        qd[:, 1] = np.sin(yaw) * lin[:, 0] + np.cos(yaw) * lin[:, 1]
        qd[:, 2] = lin[:, 2]
        c, s = np.cos(yaw), np.sin(yaw)
        ang_w = np.stack(
            [c * ang[:, 0] - s * ang[:, 1], s * ang[:, 0] + c * ang[:, 1], ang[:, 2]], 1
        )
        for n in range(len(t)):
            R = np.empty(9)
            mujoco.mju_quat2Mat(R, q[n, 3:7])
            qd[n, 3:6] = R.reshape(3, 3).T @ ang_w[n]
        qd[:, robot.dof_ids("legs")] = library.walk["leg_vel"][i, j, k]
        zmp = metrics.multibody_zmp(robot, q, qd, walk_qacc(cycle, t, qd))
        margin = support_margins(cycle, t, zmp)
        assert margin.min() > 0.005, (index, margin.min())
        assert dt > 0


def test_generation_without_the_dynamics_filter_would_leave_the_foot(robot, params):
    """Why the CoM is re-planned: the pendulum alone ignores the swing legs and the waddle."""
    from olaf.reference.params import replace

    raw = solve_walk_command(robot, replace(params, walk={"dynamics_passes": 0}), (0.4, 0.0, 0.0))
    filt = solve_walk_command(robot, params, (0.4, 0.0, 0.0))
    assert raw["stats"]["zmp_tracking"] > 3 * filt["stats"]["zmp_tracking"]
    assert filt["stats"]["zmp_tracking"] < 0.01


# --- the online reference: no slide, clearance, foot distance, contact flags ---------------------


@pytest.fixture(scope="session")
def rollouts(robot, params, walk_gen):
    out = {}
    for cmd in commands(params):
        ref, phase, frames = walk_rollout(walk_gen, cmd)
        out[cmd] = (ref, to_qpos(robot, ref))
    return out


def test_stance_feet_do_not_slide(robot, rollouts):
    worst = 0.0
    for ref, q in rollouts.values():
        worst = max(worst, metrics.stance_slip(robot, q, ref.contact.numpy() > 0.5, periodic=False))
    assert worst < 1e-3, worst  # rolling moves the contact material point by < 1 mm per sample


def test_stance_foot_stays_put_between_grid_phases(robot, walk_gen):
    """Interpolated phases (4 per grid interval) keep the flat stance foot in place too."""
    ref, phase, _ = walk_rollout(walk_gen, (0.4, 0.0, 0.0), n_per_node=4)
    pos, rot, _ = site_poses(robot, to_qpos(robot, ref))
    cycle_T = walk_gen.period
    # left foot flat stance: after the heel roll, before the toe roll
    p = walk_gen.library.params.walk
    t = phase.numpy() * cycle_T
    ts, tds = cycle_T / 2, p.double_support * cycle_T / 2
    flat = (t > p.front_roll * tds + 1e-3) & (t < ts + (1 - p.rear_roll) * tds - 1e-3)
    drift = np.linalg.norm(pos[flat, 0] - pos[flat, 0].mean(0), axis=1).max()
    assert drift < 1e-3, drift


def test_feet_stay_more_than_1cm_apart(robot, rollouts):
    worst = min(metrics.foot_distance(robot, q).min() for _, q in rollouts.values())
    assert worst > 0.01, worst


def test_swing_clears_the_ground_by_3cm(robot, rollouts):
    for cmd, (ref, q) in rollouts.items():
        h = metrics.foot_heights(robot, q)
        assert metrics.swing_clearance(h, ref.contact.numpy()) >= 0.03, cmd


def test_contact_flags_agree_with_foot_heights(robot, rollouts):
    for cmd, (ref, q) in rollouts.items():
        h = metrics.foot_heights(robot, q)
        c = ref.contact.numpy() > 0.5
        assert np.abs(h[c]).max() < 1e-3, cmd  # a foot flagged in contact touches the ground
        # a swing foot is off the ground, except at the sample of lift-off / touchdown
        inner = ~c & ~np.roll(c, 1, 0) & ~np.roll(c, -1, 0)
        assert h[inner].min() > 1e-3, cmd
        assert c.any(1).all()


# --- the generator f ----------------------------------------------------------------------------


def test_generator_output_shapes_dtypes_and_devices(robot, library):
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    n = 37
    for dev in devices:
        gens = {
            k: build_generator(robot, k, library=library, device=dev) for k in ("walk", "stand")
        }
        frame = torch.rand(n, 3, device=dev)
        for kind, gen in gens.items():
            g = torch.rand(n, len(gen.command_names), device=dev)
            ref = gen(frame, g, torch.rand(n, device=dev))
            shapes = {"joint_pos": (n, 15), "joint_vel": (n, 15), "contact": (n, 2)}
            for name in ("torso_pos", "torso_lin_vel", "torso_ang_vel"):
                shapes[name] = shapes[name + "_w"] = (n, 3)
            shapes["torso_quat"] = shapes["torso_quat_w"] = (n, 4)
            shapes["foot_pos"] = shapes["foot_pos_w"] = (n, 2, 3)
            shapes["com"] = shapes["com_w"] = shapes["frame"] = (n, 3)
            world = {k: getattr(ref, k) for k in shapes if k.endswith("_w")}
            for name, t in {**ref.as_dict(), **world}.items():
                assert tuple(t.shape) == shapes[name], (kind, name)
                assert t.device.type == dev and t.dtype == torch.float32 and torch.isfinite(t).all()
            torch.testing.assert_close(ref.torso_quat.norm(dim=1), torch.ones(n, device=dev))
            assert set(ref.contact.unique().tolist()) <= {0.0, 1.0}


def test_generator_reproduces_the_grid_nodes(walk_gen, library):
    i, j, k, ph = 2, 0, 1, 17
    g = torch.zeros(1, 6)
    g[0, 3:6] = torch.tensor([float(library.walk_axes[a][b]) for a, b in enumerate((i, j, k))])
    ref = walk_gen(torch.zeros(1, 3), g, torch.tensor([ph / library.n_phase]))
    w = library.walk
    np.testing.assert_allclose(ref.joint_pos[0, :12].numpy(), w["leg_pos"][i, j, k, ph], atol=1e-5)
    np.testing.assert_allclose(ref.joint_vel[0, :12].numpy(), w["leg_vel"][i, j, k, ph], atol=1e-4)
    np.testing.assert_allclose(ref.torso_pos[0].numpy(), w["torso_pos"][i, j, k, ph], atol=1e-6)
    np.testing.assert_allclose(ref.torso_quat[0].numpy(), w["torso_quat"][i, j, k, ph], atol=1e-6)


def test_phase_wraps_periodically(walk_gen):
    n = 8
    g = torch.zeros(n, 6)
    g[:, 3:6] = torch.tensor([0.3, -0.05, 0.2])
    phase = torch.linspace(0, 1, n + 1)[:-1]
    a = walk_gen(torch.zeros(n, 3), g, phase)
    b = walk_gen(torch.zeros(n, 3), g, phase + 1.0)
    c = walk_gen(torch.zeros(n, 3), g, phase - 2.0)
    torch.testing.assert_close(a.joint_pos, b.joint_pos, atol=1e-5, rtol=0)
    torch.testing.assert_close(a.joint_pos, c.joint_pos, atol=1e-5, rtol=0)
    # just below 1 the reference blends back into phase 0 (no jump at the seam)
    end = walk_gen(torch.zeros(2, 3), g[:2], torch.tensor([1 - 1e-6, 0.0]))
    torch.testing.assert_close(end.joint_pos[0], end.joint_pos[1], atol=1e-3, rtol=0)


@pytest.mark.parametrize("command", [(0.4, 0.15, 0.8), (-0.2, 0.0, -0.8), (0.0, 0.0, 0.0)])
def test_reference_velocities_match_finite_differences_of_its_positions(walk_gen, command):
    """Along the phase (and with the path frame moving with the command), the change of every
    position field is the integral of its velocity field (trapezoid rule per grid interval)."""
    ref, phase, frames = walk_rollout(walk_gen, command, cycles=1.0)
    dt = walk_gen.period / walk_gen.library.n_phase

    def check(x, v, name, rel=0.1, abs_=0.02):
        fd = (x[1:] - x[:-1]) / dt
        mid = 0.5 * (v[1:] + v[:-1])
        scale = v.abs().max()
        err = (fd - mid).abs().max()
        assert err < rel * scale + abs_, (name, float(err), float(scale))

    check(ref.joint_pos[:, :12], ref.joint_vel[:, :12], "joints")
    check(ref.torso_pos_w, ref.torso_lin_vel_w, "torso position", abs_=0.005)
    dq = quat_mul(ref.torso_quat_w[1:], quat_conj(ref.torso_quat_w[:-1]))
    fd_ang = quat_to_rotvec(dq) / dt
    mid = 0.5 * (ref.torso_ang_vel_w[1:] + ref.torso_ang_vel_w[:-1])
    assert (fd_ang - mid).abs().max() < 0.1 * ref.torso_ang_vel_w.abs().max() + 0.02
    # the path-frame velocity is the world velocity in the frame's axes
    torch.testing.assert_close(pf.vec_to_world(frames, ref.torso_lin_vel), ref.torso_lin_vel_w)
    # the torso travels with the command on average
    v_mean = ref.torso_lin_vel[:, :2].mean(0)
    assert torch.allclose(v_mean, torch.tensor(command[:2], dtype=torch.float32), atol=0.02)


def test_quaternion_interpolation_stays_unit_and_takes_the_short_way():
    a = torch.tensor([1.0, 0.0, 0.0, 0.0])
    b = -quat_from_rpy(
        torch.tensor(0.0), torch.tensor(0.4), torch.tensor(0.0)
    )  # same rotation class, flipped sign
    table = torch.stack([torch.cat([a, torch.zeros(1)]), torch.cat([b, torch.ones(1)])])
    interp = GridInterpolator(
        [torch.tensor([0.0, 1.0])], table, periodic=False, quat_cols=slice(0, 4)
    )
    out = interp(torch.tensor([[0.5]]))
    q = out[0, :4] / out[0, :4].norm()
    half = quat_from_rpy(torch.tensor(0.0), torch.tensor(0.2), torch.tensor(0.0))
    assert min((q - half).norm(), (q + half).norm()) < 1e-3  # halfway: 0.2 rad, not the long way
    assert out[0, 4] == pytest.approx(0.5)


def test_walk_reference_between_grid_commands_is_continuous(walk_gen):
    g = torch.zeros(3, 6)
    g[:, 3] = torch.tensor([0.19999, 0.2, 0.20001])  # between grid points vx = 0 and 0.4
    ref = walk_gen(torch.zeros(3, 3), g, torch.full((3,), 0.3))
    assert (ref.joint_pos[0] - ref.joint_pos[2]).abs().max() < 1e-3


def test_neck_targets_pass_through_within_their_limits(walk_gen, stand_gen, robot):
    lo, hi = robot.joint_range("neck").T
    neck = torch.tensor([[0.3, -0.5, 0.2], [-2.0, 2.0, 0.0]])
    g = torch.zeros(2, 6)
    g[:, :3] = neck
    ref = walk_gen(torch.zeros(2, 3), g, torch.zeros(2))
    expect = torch.maximum(
        torch.minimum(neck, torch.tensor(hi, dtype=torch.float32)),
        torch.tensor(lo, dtype=torch.float32),
    )
    torch.testing.assert_close(ref.joint_pos[:, 12:], expect)
    gs = torch.zeros(2, 7)
    gs[:, :3] = neck
    gs[:, 6] = 0.38
    torch.testing.assert_close(stand_gen(torch.zeros(2, 3), gs).joint_pos[:, 12:], expect)


def test_standing_reference_follows_the_control_input_with_feet_fixed(robot, stand_gen, library):
    """At grid nodes and between them: torso orientation and height as commanded, feet at the
    stance, the CoM over the midpoint of the feet, all velocities zero."""
    frame = torch.tensor([[0.5, -0.3, 1.2]] * 3)
    g = torch.zeros(3, 7)
    g[:, 3:7] = torch.tensor(
        [[0.12, -0.2, 0.35, 0.33], [0.0, 0.0, 0.0, 0.365], [-0.05, 0.1, -0.2, 0.39]]
    )
    ref = stand_gen(frame, g)
    want = quat_from_rpy(g[:, 3], g[:, 4], g[:, 5])
    ang = quat_to_rotvec(quat_mul(quat_conj(want), ref.torso_quat)).norm(dim=1)
    assert ang[0] < 1e-4 and ang.max() < math.radians(1.0)
    torch.testing.assert_close(ref.torso_pos[:, 2], g[:, 6])
    assert ref.joint_vel.abs().max() == 0 and ref.torso_lin_vel.abs().max() == 0
    pos, _, com = site_poses(robot, to_qpos(robot, ref))
    w = foot_geometry(robot).stance_width
    feet_p = pf.pos_to_path(frame, torch.tensor(pos, dtype=torch.float32))
    expect = torch.tensor([[0.0, w / 2, 0.0], [0.0, -w / 2, 0.0]])
    err = (feet_p - expect).norm(dim=-1)
    assert err[0].max() < 1e-4 and err.max() < 3e-3, err  # exact at a node, close between
    com_p = pf.pos_to_path(frame, torch.tensor(com, dtype=torch.float32))
    assert com_p[:, :2].norm(dim=1).max() < 1e-3
    assert library.stats["stand"]["com_margin"].min() > 0.03


# --- cache and throughput ------------------------------------------------------------------------


def test_generation_is_deterministic_whatever_the_worker_count(robot):
    one = build_library(
        robot, load_reference_params(overrides=TINY + ["workers=1"]), progress=False
    )
    two = build_library(
        robot, load_reference_params(overrides=TINY + ["workers=2"]), progress=False
    )
    assert one.key == two.key
    for k in one.walk:
        np.testing.assert_array_equal(one.walk[k], two.walk[k])
    for k in one.stand:
        np.testing.assert_array_equal(one.stand[k], two.stand[k])


def test_cache_is_keyed_by_model_and_generator_parameters(robot, tmp_path, capsys):
    base = load_reference_params(overrides=TINY + ["workers=1"])
    lib = load_library(robot, base, cache_dir=tmp_path, progress=True)
    path = cache_file(robot, base, tmp_path)
    assert (
        path.exists() and "reference library" in capsys.readouterr().err
    )  # built, with a progress bar
    mtime = path.stat().st_mtime_ns
    again = load_library(robot, base, cache_dir=tmp_path, progress=True)
    assert path.stat().st_mtime_ns == mtime and capsys.readouterr().err == ""  # read, not rebuilt
    np.testing.assert_array_equal(again.walk["leg_pos"], lib.walk["leg_pos"])
    # a generator parameter changes the key (and the cache file); the path frame's do not
    changed = load_reference_params(overrides=TINY + ["workers=1", "walk.step_height=0.06"])
    assert cache_file(robot, changed, tmp_path) != path
    online = load_reference_params(overrides=TINY + ["workers=1", "path_frame.max_yaw=0.5"])
    assert cache_file(robot, online, tmp_path) == path
    rebuilt = load_library(robot, changed, cache_dir=tmp_path, progress=False)
    assert cache_file(robot, changed, tmp_path).exists()
    assert not np.array_equal(rebuilt.walk["foot_pos"], lib.walk["foot_pos"])

    # the model's content is in the key too (MJCF and params.yaml)
    class Edited:
        def content_hash(self):
            return robot.content_hash() + "-edited"

    assert library_key(Edited(), base) != library_key(robot, base)


def test_bench_generator_times_8192_worlds(walk_gen):
    out = bench_generator(8192, generator=walk_gen, device="cpu", repeats=3)
    assert out["n"] == 8192 and 0 < out["seconds"] < 2.0


def _moving_stand_command(t: torch.Tensor, ranges: dict) -> torch.Tensor:
    """A smooth g(t) that sweeps the torso's roll, pitch, yaw and height inside their grid, with
    the neck still: (len(t), 7)."""
    names = ("torso_roll", "torso_pitch", "torso_yaw", "torso_height")
    cols = [torch.zeros_like(t)] * 3
    for k, name in enumerate(names):
        lo, hi = ranges[name]
        mid, half = 0.5 * (lo + hi), 0.4 * (hi - lo)
        cols.append(mid + half * torch.sin(1.3 * t + k))
    return torch.stack(cols, 1)


def test_the_standing_reference_moves_at_the_rate_of_its_poses_along_a_moving_command(
    stand_gen,
):
    """x_t is consistent while g_t moves: the torso's linear and angular velocity and the joint
    velocities are the time derivative of the torso position, orientation and joint positions
    (central finite differences along the same command), not zero."""
    t = torch.linspace(0.0, 4.0, 81)
    h = 1e-3
    ranges = stand_gen.command_ranges
    g, g_plus, g_minus = (_moving_stand_command(t + d, ranges) for d in (0, h, -h))
    rate = (g_plus - g_minus) / (2 * h)
    frame = torch.zeros(len(t), 3)
    ref = stand_gen(frame, g, g_rate=rate)
    plus, minus = stand_gen(frame, g_plus), stand_gen(frame, g_minus)
    fd_pos = (plus.torso_pos - minus.torso_pos) / (2 * h)
    fd_joint = (plus.joint_pos - minus.joint_pos) / (2 * h)
    dq = quat_mul(plus.torso_quat, quat_conj(minus.torso_quat))  # rotation over 2h, frame axes
    fd_ang = 2.0 * dq[:, 1:] * torch.sign(dq[:, :1]) / (2 * h)
    assert ref.torso_lin_vel.abs().max() > 1e-2 and ref.torso_ang_vel.abs().max() > 1e-2
    assert ref.joint_vel[:, :12].abs().max() > 1e-1  # the legs move to carry the torso
    for got, want in (
        (ref.torso_lin_vel, fd_pos),
        (ref.torso_ang_vel, fd_ang),
        (ref.joint_vel, fd_joint),
    ):
        scale = want.abs().max()
        # a few central differences straddle a cell face of the grid, where the slope jumps
        err = (got - want).abs().max(dim=1).values / scale
        assert torch.quantile(err, 0.9) < 2e-3, float(torch.quantile(err, 0.9))
        assert err.max() < 5e-2, float(err.max())


def test_a_standing_command_that_holds_still_gives_zero_reference_velocities(stand_gen):
    g = _moving_stand_command(torch.zeros(3), stand_gen.command_ranges)
    ref = stand_gen(torch.zeros(3, 3), g, g_rate=torch.zeros_like(g))
    assert ref.torso_lin_vel.abs().max() == 0 and ref.joint_vel.abs().max() == 0
    assert ref.torso_ang_vel.abs().max() == 0

"""The paper's reward terms (Table II) and weights (Table III), on constructed states."""

import math
from types import SimpleNamespace

import pytest
import torch

from olaf.config import ConfigError
from olaf.managers.base import resolve_term
from olaf.managers.reward import RewardManager
from olaf.robot import load_robot
from olaf.rotations import quat_box_minus, quat_from_rpy
from olaf.tasks import TermCfg, ThermalCfg, load_task
from olaf.terms import rewards as R
from olaf.terms.selection import BodyIds

ROBOT = load_robot()
GROUPS = ROBOT.groups  # backbone: 12 leg joints, then the neck's 3

# Table III: standing / walking weights.
TABLE_III = {
    "torso_position_xy": (1.0, 4.0),
    "torso_orientation": (2.0, 1.5),
    "linear_velocity_xy": (1.5, 2.5),
    "linear_velocity_z": (1.0, 1.0),
    "angular_velocity_z": (1.5, 1.5),
    "leg_joint_position": (15.0, 15.0),
    "neck_joint_position": (40.0, 40.0),
    "leg_joint_velocity": (1.0e-3, 1.0e-3),
    "neck_joint_velocity": (0.5, 0.5),
    "contact": (2.0, 1.0),
    "survival": (20.0, 20.0),
    "neck_action_rate": (5.0, 10.0),
    "leg_action_rate": (2.0, 5.0),
    "leg_action_acceleration": (0.5, 1.0),
    "neck_action_acceleration": (15.0, 10.0),
    "neck_temperature": (2.0, 2.0),
    "joint_limits": (0.5, 0.2),
    "foot_foot_collision": (10.0, 10.0),
    "impact_reduction": (2.5e-3, 2.5e-3),
    "joint_torques": (1.0e-3, 1.0e-3),
    "joint_acceleration": (2.5e-6, 2.5e-6),
}


@pytest.mark.parametrize("task, column", [("olaf_stand", 0), ("olaf_walk", 1)])
def test_reward_weights_are_table_III(task, column):
    cfg = load_task(task)
    for name, weights in TABLE_III.items():
        assert cfg.rewards[name].weight == pytest.approx(weights[column]), name
    # Table III lists no angular-velocity-xy weight: BDX's 0.5.
    assert cfg.rewards["angular_velocity_xy"].weight == 0.5
    assert set(cfg.rewards) == set(TABLE_III) | {"angular_velocity_xy"}


def test_thermal_cbf_is_zero_while_below_the_limit_and_cooling():
    t = torch.tensor([[70.0, 75.0, 79.9]])
    cooling = torch.tensor([[-0.1, 0.0, -1.0]])
    assert R.thermal_cbf_penalty(t, cooling, 80.0, 0.312).item() == 0.0


def test_thermal_cbf_allows_heating_up_to_gamma_times_the_margin():
    t = torch.tensor([[70.0]])
    allowed = 0.312 * (80.0 - 70.0)
    assert R.thermal_cbf_penalty(t, torch.tensor([[allowed]]), 80.0, 0.312).item() == 0.0
    pen = R.thermal_cbf_penalty(t, torch.tensor([[allowed + 0.5]]), 80.0, 0.312).item()
    assert pen == pytest.approx(-0.5)


def test_thermal_cbf_penalizes_being_hot_unless_cooling_fast_enough():
    t = torch.tensor([[84.0, 84.0]])
    rate = torch.tensor([[0.0, -0.312 * 4.0]])  # not cooling; cooling exactly fast enough
    pen = R.thermal_cbf_penalty(t, rate, 80.0, 0.312)
    assert pen.item() == pytest.approx(-0.312 * 4.0)  # only the first actuator violates


def test_gamma_T_0312_keeps_the_barrier_feasible_at_the_85C_clip():
    """At the clip with no torque the model cools at alpha (85 - T_amb): the barrier holds."""
    alpha, t_amb, t = 0.038, 43.94, 85.0
    rate = -alpha * (t - t_amb)
    assert R.thermal_cbf_penalty(torch.tensor([[t]]), torch.tensor([[rate]]), 80.0, 0.312) == 0.0
    assert R.thermal_cbf_penalty(torch.tensor([[t]]), torch.tensor([[rate]]), 80.0, 0.33) < 0.0


def test_joint_limit_cbf_is_zero_inside_the_margin_and_penalizes_approach():
    q_min, q_max = torch.tensor([-1.0]), torch.tensor([1.0])
    inside = R.joint_limit_cbf_penalty(
        torch.tensor([[0.0]]), torch.tensor([[0.0]]), q_min, q_max, 0.1, 20.0
    )
    assert inside.item() == 0.0
    # 0.05 rad past the lower margin, at rest: violation gamma * 0.05 = 1.0
    q = torch.tensor([[-0.95]])
    past = R.joint_limit_cbf_penalty(q, torch.tensor([[0.0]]), q_min, q_max, 0.1, 20.0)
    assert past.item() == pytest.approx(-1.0, rel=1e-5)
    # moving back inside fast enough satisfies it
    back = R.joint_limit_cbf_penalty(q, torch.tensor([[1.5]]), q_min, q_max, 0.1, 20.0)
    assert back.item() == 0.0
    # rushing toward the upper limit from inside the margin band: qd > gamma * h
    rush = R.joint_limit_cbf_penalty(
        torch.tensor([[0.8]]), torch.tensor([[3.0]]), q_min, q_max, 0.1, 20.0
    )
    assert rush.item() == pytest.approx(-(3.0 - 20.0 * 0.1), rel=1e-5)


def test_orientation_error_is_the_so3_log_map():
    q_ref = quat_from_rpy(torch.tensor([0.0]), torch.tensor([0.0]), torch.tensor([0.3]))
    q = quat_from_rpy(torch.tensor([0.0]), torch.tensor([0.2]), torch.tensor([0.3]))
    err = quat_box_minus(q, q_ref)
    torch.testing.assert_close(err, torch.tensor([[0.0, 0.2, 0.0]]), atol=1e-6, rtol=0)


def _env_with(num=2, **state):
    idx = SimpleNamespace(legs=torch.arange(12), neck=torch.arange(12, 15))
    z = torch.zeros(num, 15)
    ref = SimpleNamespace(
        torso_pos=torch.zeros(num, 3),
        torso_quat=torch.tensor([[1.0, 0, 0, 0]]).repeat(num, 1),
        torso_lin_vel=torch.zeros(num, 3),
        torso_ang_vel=torch.zeros(num, 3),
        joint_pos=z.clone(),
        joint_vel=z.clone(),
        contact=torch.ones(num, 2),
    )
    s = dict(
        torso_pos_p=torch.zeros(num, 3),
        torso_quat_p=torch.tensor([[1.0, 0, 0, 0]]).repeat(num, 1),
        torso_lin_vel_p=torch.zeros(num, 3),
        torso_ang_vel_p=torch.zeros(num, 3),
        q=z.clone(),
        qd=z.clone(),
        qdd=z.clone(),
        torque_sq=z.clone(),
        temperature_clipped=torch.full((num, 15), 70.0),
        temperature_rate_clipped=z.clone(),
        foot_contact=torch.ones(num, 2, dtype=torch.bool),
        foot_foot_contact=torch.zeros(num, dtype=torch.bool),
        foot_dvz_sq_clipped=torch.zeros(num, 2),
    )
    s.update(state)
    actions = SimpleNamespace(current=z.clone(), previous=z.clone(), before_previous=z.clone())
    limits = torch.tensor([[-1.0, 1.0]]).repeat(15, 1)
    return SimpleNamespace(
        num_envs=num,
        device="cpu",
        robot=ROBOT,
        dt=0.02,
        index=idx,
        ref=ref,
        state=SimpleNamespace(**s),
        actions=actions,
        action_scale=torch.full((15,), 0.5),
        joint_limits=limits,
        terminations=SimpleNamespace(terminated=torch.zeros(num, dtype=torch.bool)),
        sim=SimpleNamespace(physics_dt=1 / 600, decimation=12, set_impact_dv_max=lambda v: None),
        cfg=SimpleNamespace(thermal=ThermalCfg()),  # T_max 80 degC, the thermal barrier's limit
    )


def test_imitation_terms_are_one_on_the_reference_and_penalties_zero():
    env = _env_with()
    for name in (
        "torso_position_xy",
        "torso_orientation",
        "linear_velocity_xy",
        "angular_velocity_z",
    ):
        assert torch.all(_term(env, name) == 1.0), name
    assert torch.all(R.contact(env) == 2.0)
    for name in (
        "leg_joint_position",
        "neck_joint_velocity",
        "joint_torques",
        "leg_action_rate",
        "neck_action_acceleration",
        "foot_foot_collision",
        "impact_reduction",
    ):
        assert torch.all(_term(env, name) == 0.0), name


def test_torso_position_kernel_matches_hand_computation():
    env = _env_with(torso_pos_p=torch.tensor([[0.05, 0.0, 0.4], [0.0, -0.1, 0.4]]))
    expected = torch.tensor([math.exp(-200 * 0.0025), math.exp(-200 * 0.01)])
    torch.testing.assert_close(R.torso_position_xy(env), expected)


def test_action_rate_and_acceleration_use_the_last_three_position_targets():
    # a_t in the paper are PD position targets: the unit actions times the scale (0.5 rad)
    env = _env_with(num=1)
    env.actions.current[0, 0] = 0.3  # a leg joint
    env.actions.previous[0, 0] = 0.1
    env.actions.before_previous[0, 0] = 0.05
    env.actions.current[0, 13] = 0.2  # neck yaw
    assert _one(env, "leg_action_rate") == pytest.approx(-((0.5 * 0.2) ** 2))
    expected = -((0.5 * (0.3 - 0.2 + 0.05)) ** 2)
    assert _one(env, "leg_action_acceleration") == pytest.approx(expected)
    assert _one(env, "neck_action_rate") == pytest.approx(-((0.5 * 0.2) ** 2))


def test_survival_is_paid_while_up_and_not_on_the_step_that_fails():
    env = _env_with()
    env.terminations.terminated = torch.tensor([False, True])
    assert R.survival(env).tolist() == [1.0, 0.0]


def test_contact_counts_feet_matching_the_reference():
    env = _env_with(num=1, foot_contact=torch.tensor([[True, False]]))
    assert R.contact(env).item() == 1.0


def test_reward_manager_scales_by_dt_and_drops_zero_weights():
    cfg = load_task(
        "olaf_walk", ["rewards.survival.weight=2.0", "rewards.impact_reduction.weight=0"]
    ).rewards
    env = _env_with()
    only = {k: v for k, v in cfg.items() if k in ("survival", "impact_reduction", "contact")}
    m = RewardManager(only, env)
    assert "impact_reduction" not in m.names
    r = m.compute()
    # survival 2.0 * 1 + contact 1.0 * 2 feet, times dt
    torch.testing.assert_close(r, torch.full((2,), (2.0 + 2.0) * 0.02))


def test_only_positive_rewards_floor_a_step_at_zero_but_log_every_term():
    """The tasks take the paper's plain sum; with the floor on, a world whose penalties
    outweigh survival earns 0, never less, and the per-term episode sums still see the
    penalty."""
    cfg = load_task("olaf_stand").rewards
    assert not load_task("olaf_stand").only_positive_rewards
    assert not load_task("olaf_walk").only_positive_rewards
    only = {k: v for k, v in cfg.items() if k in ("survival", "leg_action_rate")}
    env = _env_with()
    env.actions.current[1, 0] = 10.0  # world 1: a 5 rad target jump on one leg joint
    clipped = RewardManager(only, env, only_positive=True)
    r = clipped.compute()
    assert r[0].item() == pytest.approx(20.0 * 0.02) and r[1].item() == 0.0
    rate = clipped.names.index("leg_action_rate")
    assert clipped.episode_sums[1, rate].item() == pytest.approx(-2.0 * 25.0 * 0.02)
    assert RewardManager(only, env, only_positive=False).compute()[1].item() < 0.0


def test_unknown_reward_term_fails_with_the_known_ones():
    bad = {"torso_wobble": TermCfg(weight=1.0)}
    with pytest.raises(ConfigError, match="unknown reward term 'torso_wobble'; known: .*survival"):
        RewardManager(bad, _env_with())


WALK_REWARDS = load_task("olaf_walk").rewards


def _term(env, name, **params):
    """The walking task's reward entry ``name`` (its function and parameters, ``params`` on
    top), built for ``env`` as the reward manager builds it, evaluated."""
    entry = WALK_REWARDS[name]
    term = resolve_term(R, "reward", name, entry.func, {**entry.params, **params}, env)
    return term(env)


def _one(env, name, **params):
    return _term(env, name, **params)[0].item()


def test_every_table_II_term_against_a_hand_computed_value():
    """One constructed state with a known error in each quantity; each term's value by hand."""
    env = _env_with(num=1)
    s, ref = env.state, env.ref
    s.torso_pos_p[0] = torch.tensor([0.03, -0.04, 0.4])  # 5 cm off in xy (z is not scored)
    # pitched 0.2 rad about y, and stored as -q: the same rotation (the log map's double cover)
    s.torso_quat_p[0] = -torch.tensor([math.cos(0.1), 0.0, math.sin(0.1), 0.0])
    s.torso_lin_vel_p[0] = torch.tensor([0.1, -0.2, 0.05])
    s.torso_ang_vel_p[0] = torch.tensor([0.3, 0.0, -0.4])
    s.q[0, 2], s.q[0, 13] = 0.1, -0.2  # left hip pitch, neck yaw
    s.qd[0, 3], s.qd[0, 12] = 1.0, 0.5  # left knee, neck pitch
    ref.joint_vel[0, 3] = 0.5
    s.qdd[0, 0] = 100.0
    s.torque_sq[0, :] = 2.0
    s.foot_foot_contact[0] = True
    s.foot_dvz_sq_clipped[0] = torch.tensor([0.25, 0.04])
    expected = {
        "torso_position_xy": math.exp(-200.0 * 0.05**2),
        "torso_orientation": math.exp(-20.0 * 0.2**2),
        "linear_velocity_xy": math.exp(-8.0 * (0.01 + 0.04)),
        "linear_velocity_z": math.exp(-8.0 * 0.0025),
        "angular_velocity_xy": math.exp(-2.0 * 0.09),
        "angular_velocity_z": math.exp(-2.0 * 0.16),
        "leg_joint_position": -0.01,
        "neck_joint_position": -0.04,
        "leg_joint_velocity": -0.25,
        "neck_joint_velocity": -0.25,
        "joint_acceleration": -1.0e4,
        "joint_torques": -30.0,
        "foot_foot_collision": -1.0,
        # (0.25 + 0.04) (m/s)^2 of velocity change over 12 substeps of 1/600 s: a mean squared
        # rate of 0.29 / (12 / 600^2) (m/s^2)^2
        "impact_reduction": -0.29 * 600**2 / 12,
        "survival": 1.0,
    }
    for name, value in expected.items():
        assert _one(env, name) == pytest.approx(value, rel=1e-5), name


def test_the_impact_term_at_the_papers_weight_is_felt_on_a_hard_touchdown_and_saturates():
    """As a velocity rate, a 0.5 m/s touchdown stopped within 3 substeps costs a real share of
    the survival reward at Table III's weights (as a velocity change in m/s it would be 1e-5)."""
    cfg = load_task("olaf_walk").rewards
    w_impact, w_survival = cfg["impact_reduction"].weight, cfg["survival"].weight
    a_max = cfg["impact_reduction"].params["a_max"]
    env = _env_with(num=1)
    handed = []
    env.sim.set_impact_dv_max = handed.append
    impact = R.ImpactReduction(env, a_max=a_max)
    assert handed == [pytest.approx(a_max / 600)]  # saturation of each substep's velocity change
    env.state.foot_dvz_sq_clipped[0] = torch.tensor([3 * min(0.5 / 3, handed[0]) ** 2, 0.0])
    share = w_impact * -impact(env).item() / w_survival
    assert 0.1 < share < 1.0
    # at most every substep saturated on both feet: bounded, whatever the contact solver does
    env.state.foot_dvz_sq_clipped[0] = torch.full((2,), 12 * handed[0] ** 2)
    assert -impact(env).item() == pytest.approx(2 * a_max**2, rel=1e-5)


def test_neck_temperature_term_reads_the_neck_only_and_the_clipped_rate():
    env = _env_with(num=1)
    env.state.temperature_clipped[0, :12] = 85.0  # hot legs: not the neck's business
    env.state.temperature_rate_clipped[0, :12] = 5.0
    env.state.temperature_clipped[0, 12] = 84.0  # neck pitch above T_max, not cooling
    assert _one(env, "neck_temperature") == pytest.approx(-0.312 * 4.0, rel=1e-5)


def test_joint_limits_term_covers_every_backbone_joint():
    env = _env_with(num=1)
    env.state.q[0, 5] = 0.95  # ankle roll 0.05 past the upper margin (limits +-1 here)
    env.state.q[0, 14] = -0.95  # neck roll 0.05 past the lower margin
    assert _one(env, "joint_limits", margin=0.1, gamma=20.0) == pytest.approx(-2.0, rel=1e-4)


def test_the_thermal_barrier_limit_is_the_tasks_one_t_max():
    """thermal.T_max is the one place the limit is set: the barrier reads it unless the term
    is given its own t_max."""
    env = _env_with()
    env.state.temperature_clipped[:, 12] = 78.0  # neck pitch, not cooling
    assert _one(env, "neck_temperature") == 0.0  # below 80 degC: allowed
    env.cfg = SimpleNamespace(thermal=ThermalCfg(T_max=75.0))
    assert _one(env, "neck_temperature") == pytest.approx(-0.312 * 3.0, rel=1e-5)
    assert _one(env, "neck_temperature", t_max=80.0) == 0.0


# ---------------------------------------------------------------------------------------------
# Terms as a researcher adds them: a joint selection, a term in any module, a term with state


def test_a_joint_term_acts_on_the_joints_its_selection_names():
    """A group, a list of names and a pattern select the same way; the paper's leg and neck
    terms are one function with two selections."""
    env = _env_with(num=1)
    env.state.q[0, 3] = 0.1  # left knee
    env.state.q[0, 9] = 0.2  # right knee
    env.state.q[0, 13] = 0.3  # neck yaw
    assert _one(env, "leg_joint_position") == pytest.approx(-(0.01 + 0.04))
    assert _one(env, "neck_joint_position") == pytest.approx(-0.09)
    assert _one(env, "leg_joint_position", joints=".*_knee") == pytest.approx(-(0.01 + 0.04))
    assert _one(env, "leg_joint_position", joints=["left_knee"]) == pytest.approx(-0.01)
    assert _one(env, "leg_joint_position", joints="right_leg") == pytest.approx(-0.04)


@pytest.mark.parametrize(
    "joints, message",
    [
        ("left_elbow", "selects no backbone joints"),
        (["left_knee", "tail"], r"unknown backbone joints \['tail'\]"),
        ("(", "is not a group or a pattern"),
        (3, "expected a group name, a list of names or a pattern"),
    ],
)
def test_a_bad_joint_selection_is_one_line_naming_the_term(joints, message):
    with pytest.raises(ConfigError, match=f"reward term 'leg_joint_position'.*{message}"):
        _term(_env_with(), "leg_joint_position", joints=joints)


def test_a_term_without_its_required_selection_is_refused_when_the_task_is_built():
    bad = {"leg_joint_position": TermCfg(weight=1.0, func="joint_position")}
    with pytest.raises(ConfigError, match="parameter 'joints' is required"):
        RewardManager(bad, _env_with())


def upright_bonus(env, height: float = 0.5) -> torch.Tensor:
    """A term defined outside olaf: 1 where the torso is above ``height``."""
    return (env.state.torso_pos_p[:, 2] > height).float()


class StepsSinceReset:
    """A term with state per world: the steps since its world's last reset."""

    def __init__(self, env, scale: float = 1.0):
        self.count = torch.zeros(env.num_envs)
        self.scale = scale

    def __call__(self, env) -> torch.Tensor:
        self.count += 1.0
        return self.scale * self.count

    def reset(self, env_ids) -> None:
        self.count[env_ids] = 0.0


def test_a_term_may_live_in_any_module_and_keep_state_with_a_reset():
    module = __name__
    cfg = {
        "upright": TermCfg(weight=1.0, func=f"{module}:upright_bonus", params={"height": 0.3}),
        "age": TermCfg(weight=2.0, func=f"{module}:StepsSinceReset"),
    }
    env = _env_with()
    env.state.torso_pos_p[1, 2] = 0.4
    m = RewardManager(cfg, env)
    torch.testing.assert_close(m.compute(), torch.tensor([2.0, 3.0]) * 0.02)
    torch.testing.assert_close(m.compute(), torch.tensor([4.0, 5.0]) * 0.02)
    m.reset(torch.tensor([0]))  # world 0 starts again: its count, not world 1's
    torch.testing.assert_close(m.compute(), torch.tensor([2.0, 7.0]) * 0.02)
    with pytest.raises(ConfigError, match="unknown parameter 'hight'.*accepts: height"):
        RewardManager({"u": TermCfg(weight=1.0, func=f"{module}:upright_bonus",
                                    params={"hight": 0.3})}, env)  # fmt: skip
    with pytest.raises(ConfigError, match="has no 'nothing_here'"):
        RewardManager({"u": TermCfg(weight=1.0, func=f"{module}:nothing_here")}, env)
    with pytest.raises(ConfigError, match="cannot import 'no_such_module_xyz'"):
        RewardManager({"u": TermCfg(weight=1.0, func="no_such_module_xyz:f")}, env)


def feet_above(env, bodies: BodyIds, height: float = 0.05) -> torch.Tensor:
    """A term outside olaf on bodies chosen by the config: how many are above ``height``."""
    return (env.sim.views.xpos[:, bodies, 2] > height).float().sum(dim=-1)


def test_a_body_term_acts_on_the_bodies_its_selection_names():
    env = _env_with()
    env.sim.views = SimpleNamespace(xpos=torch.zeros(2, ROBOT.model.nbody, 3))
    left, right = ROBOT.body_id("left_foot"), ROBOT.body_id("right_foot")
    env.sim.views.xpos[0, left, 2] = 0.1  # world 0: the left foot up
    env.sim.views.xpos[1, [left, right], 2] = 0.1  # world 1: both
    func = f"{__name__}:feet_above"
    for bodies, expected in ((".*_foot", [1.0, 2.0]), (["right_foot"], [0.0, 1.0])):
        m = RewardManager({"up": TermCfg(weight=1.0, func=func, params={"bodies": bodies})}, env)
        torch.testing.assert_close(m.compute(), torch.tensor(expected) * 0.02)
    with pytest.raises(ConfigError, match=r"unknown bodies \['tail'\]"):
        RewardManager({"up": TermCfg(weight=1.0, func=func, params={"bodies": ["tail"]})}, env)
    with pytest.raises(ConfigError, match="'.*_fin' selects no bodies"):
        RewardManager({"up": TermCfg(weight=1.0, func=func, params={"bodies": ".*_fin"})}, env)

"""The show functions on a bench (torso fixed, backbone rigid), and the jaw study there: the
holding torques the feedforward is fitted to (paper), and tracking a spoken line with and
without it."""

from __future__ import annotations

import mujoco
import numpy as np

from olaf.robot import GROUPS, build_spec
from olaf.runtime.animation import ANIMATIONS_DIR, Clip
from olaf.runtime.costume import CostumeModel, JawFeedforward, fit_jaw_feedforward
from olaf.runtime.mechanisms import JAW, SHOW_JOINTS
from olaf.runtime.show import ServoGains, ShowController, set_show_motors
from olaf.runtime.show_maps import fit_show_maps, region_from_robot

# ---------------------------------------------------------------------------------------------
# The bench: a face-and-arms test model, its controller, and driving it.


def bench_model(robot, gravity: bool = True) -> mujoco.MjModel:
    """The show functions alone: torso fixed in the world, backbone rigid at zero angles (legs
    straight, head upright). Measuring and tuning the show servos happens here, as on a bench."""
    spec = build_spec(robot.xml_path, robot.params)
    for key in list(spec.keys):
        spec.delete(key)
    spec.delete(spec.joint("root"))
    for name in GROUPS["backbone"]:
        spec.delete(spec.actuator(name))
        spec.delete(spec.joint(name))
    set_show_motors(spec)
    if not gravity:
        spec.option.gravity = [0.0, 0.0, 0.0]
    return spec.compile()


def bench_controller(robot, costume: CostumeModel | None, feedforward=None):
    """(bench model, its show controller): the servos with the fitted maps and the robot's
    gains, the costume on the jaw, and the jaw feedforward if given."""
    model = bench_model(robot)
    ctrl = ShowController(
        model,
        fit_show_maps(region_from_robot(robot)),
        ServoGains.from_robot(robot),
        feedforward=feedforward,
        costume=costume,
    )
    return model, ctrl


def run_bench(
    controller: ShowController,
    data: mujoco.MjData,
    functional_targets: np.ndarray,
    substeps_per_target: int | None = None,
    clip: bool = True,
):
    """Drive the bench through a (T, 10) sequence of functional targets at the policy rate.
    Returns the joint positions (T, 10) and actuator torques (T, 10) after each target's step."""
    m = controller.model
    n = substeps_per_target or controller.decimation
    q_log, tau_log = [], []
    for f in functional_targets:
        controller.set_targets(f, clip=clip)
        for k in range(n):
            controller.substep(min(k, controller.decimation - 1), data)
            mujoco.mj_step(m, data)
        q_log.append(data.qpos[controller.qpos_adr].copy())
        tau_log.append(controller.actuator_torque.copy())
    return np.array(q_log), np.array(tau_log)


def measure_jaw_holding_torque(
    robot,
    costume: CostumeModel,
    angles: np.ndarray,
    hold_s: float = 1.0,
    average_s: float = 0.2,
    integral_gain: float = 0.3,
):
    """The paper's 'torque required to hold a set of uniformly sampled jaw angles', on the bench
    with the costume on and no feedforward. The servo's target is walked (integral action, as an
    operator jogging the jaw) until the jaw sits at each sampled angle; returns the measured
    angles and the mean actuator torque over the last average_s."""
    model, ctrl = bench_controller(robot, costume)
    dt_policy = model.opt.timestep * ctrl.decimation
    steps, avg = int(round(hold_s / dt_policy)), int(round(average_s / dt_policy))
    q_out, tau_out = [], []
    for angle in np.asarray(angles, dtype=float):
        data = mujoco.MjData(model)
        f = np.zeros(len(SHOW_JOINTS))
        f[JAW] = angle
        ctrl.reset(data, f)
        q_log, tau_log = [], []
        for _ in range(steps):
            q, tau = run_bench(ctrl, data, f[None], clip=False)
            q_log.append(q[0, JAW])
            tau_log.append(tau[0, JAW])
            f[JAW] += integral_gain * (angle - q[0, JAW])  # jog: the target may leave the range
        q_out.append(np.mean(q_log[-avg:]))
        tau_out.append(np.mean(tau_log[-avg:]))
    return np.array(q_out), np.array(tau_out)


def track_jaw(
    robot, costume: CostumeModel, feedforward: JawFeedforward | None, targets: np.ndarray
):
    """Follow a jaw target sequence (T,) at 50 Hz on the bench; returns the measured angles (T,)."""
    model, ctrl = bench_controller(robot, costume, feedforward)
    data = mujoco.MjData(model)
    f = np.zeros((len(targets), len(SHOW_JOINTS)))
    f[:, JAW] = targets
    ctrl.reset(data, f[0])
    q, _ = run_bench(ctrl, data, f)
    return q[:, JAW]


# ---------------------------------------------------------------------------------------------
# The jaw study: holding torques -> tau_ff, then tracking a spoken line with and without it.


def talk_jaw_targets(dt: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """(t, jaw target) of the 'hello' clip (a spoken line), padded with 0.5 s of rest."""
    clip = Clip.load(ANIMATIONS_DIR / "hello.yaml")
    t = np.arange(0.0, clip.duration + 0.5, dt)
    return t, np.array([clip.channels["jaw"](x) for x in t])


def jaw_study(robot, costume: CostumeModel | None = None, n_angles: int = 15) -> dict:
    """Measure the holding torques, fit tau_ff, and track the spoken line with and without it."""
    costume = costume or CostumeModel()
    angles = np.linspace(0.01, 0.59, n_angles)  # the jaw's range, clear of its hard stops
    q, tau = measure_jaw_holding_torque(robot, costume, angles)
    ff, rms = fit_jaw_feedforward(q, tau)
    t, target = talk_jaw_targets()
    q_pd = track_jaw(robot, costume, None, target)
    q_ff = track_jaw(robot, costume, ff, target)
    return {
        "costume": costume,
        "q": q,
        "tau": tau,
        "feedforward": ff,
        "fit_rms": rms,
        "t": t,
        "target": target,
        "q_pd": q_pd,
        "q_ff": q_ff,
        "rms_pd": float(np.sqrt(np.mean((q_pd - target) ** 2))),
        "rms_ff": float(np.sqrt(np.mean((q_ff - target) ** 2))),
        "max_pd": float(np.max(np.abs(q_pd - target))),
        "max_ff": float(np.max(np.abs(q_ff - target))),
    }

"""The runtime loop: Olaf puppeteered as on the robot, in C MuJoCo on the CPU (one world).

Each 50 Hz tick:

1. Operator input (a ``JoystickSource``: a scripted show, or nothing) -> Animation Engine
   (background loops, triggered clips, joystick) -> a pose over the animation channels, events.
2. Mode switching (``olaf.runtime.switching``): requests to walk or stand are carried out only
   where the two references agree; the control input g_t of the active policy is rate-limited.
3. The policy's observation, from the simulator, by the training code (``MujocoEnvView``);
   the exported policy (ONNX / TorchScript, ``Policy.load``) gives a_t and the PD targets.
4. 12 physics substeps at 600 Hz: the backbone's first-order hold, 37.5 Hz low-pass, PD, torque
   limits and thermal model as the C training backend runs them (``olaf.sim.native``: MuJoCo's
   own actuator dynamics, ``NativeActuators``), and the show functions' servo loops in actuator
   space (``olaf.runtime.show``).
5. Gait phase and path frame advance (OlafEnv's code), the tick is logged.

Per tick the runtime records g_t, the show-function targets (functional and actuator), the PD
targets, the mode, and events (clip starts and ends, audio triggers, switches, a fall).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from olaf.kinds import COMMAND_NAMES, build_generator
from olaf.profiling import StageTimer
from olaf.robot import load_robot
from olaf.runtime.animation import (
    CHANNEL_INDEX,
    AnimationEngine,
    EngineEvent,
    command_from_pose,
    load_library,
    show_targets_from_pose,
)
from olaf.runtime.costume import CostumeModel, JawFeedforward, fit_jaw_feedforward
from olaf.runtime.jaw_bench import measure_jaw_holding_torque
from olaf.runtime.joystick import IdleSource
from olaf.runtime.observation import MujocoEnvView, check_layout, check_term_scales
from olaf.runtime.policy import Policy, PolicyError, ReferenceStandIn
from olaf.runtime.records import PendingReference, RunSummary, TickLog, TickOutput
from olaf.runtime.show import ServoGains, ShowController, show_motor_spec
from olaf.runtime.show_maps import fit_show_maps, region_from_robot
from olaf.runtime.switching import (
    POSTURE_SLICE,
    VELOCITY_SLICE,
    RateLimiter,
    crossed,
    plan_switch,
    rates_for,
)
from olaf.sim.base import set_solver_limits
from olaf.sim.native import NativeActuators
from olaf.tasks import SimCfg, TaskCfg, load_task, stored_task

TASKS = {"stand": "olaf_stand", "walk": "olaf_walk"}


def physics_settings(tasks: dict[str, TaskCfg]) -> SimCfg:
    """The physics both policies were trained with (one world runs one): decimation and solver
    limits, which must agree between the tasks."""
    keys = ("decimation", "solver_iterations", "solver_ls_iterations")
    settings = {k: tuple(getattr(t.sim, n) for n in keys) for k, t in tasks.items()}
    if len(set(settings.values())) > 1:
        raise PolicyError(
            f"the policies were trained with different physics ({', '.join(keys)}): {settings}"
        )
    return tasks["stand"].sim


def task_config_of(policy) -> TaskCfg:
    """The task config a policy was trained with (exports carry it), else the task's YAML."""
    stored = policy.metadata.raw.get("task_config")
    if stored is None:
        return load_task(policy.metadata.task)
    return stored_task(stored, "the policy's metadata")


@dataclass
class RuntimeOptions:
    blend_s: float = 0.1  # cross-fade of the PD targets of two policies at a switch
    costume: bool = True  # the costume's torque on the jaw (part of the simulated world)
    jaw_feedforward: bool = True  # calibrate and use tau_ff(q) (paper)
    realtime: bool = False  # sleep to keep wall time >= show time
    fall_tilt_cos: float = 0.5  # torso z axis below 60 deg from vertical: a fall
    fall_height: float = 0.2  # m, torso origin below this: a fall
    stop_on_fall: bool = True
    # A gantry for exercising the machinery with the PD-on-reference stand-in, which cannot
    # balance a walk: springs hold the torso's height and keep it upright (roll, pitch), like a
    # robot hanging in a test harness. Off for real policies; never on in a claim about them.
    harness: bool = False
    harness_kz: float = 1500.0  # N/m toward the reference torso height
    harness_dz: float = 80.0  # N s/m
    harness_krot: float = 80.0  # N m/rad toward upright
    harness_drot: float = 6.0  # N m s/rad


def _torso_up(data: mujoco.MjData, torso: int) -> float:
    return float(data.xmat[torso][8])


class Runtime:
    """The whole runtime for one C MuJoCo world. ``policies``: {"stand": Policy, "walk": Policy}
    (exported files or ``ReferenceStandIn``s; a missing kind gets a stand-in, said loudly)."""

    def __init__(
        self,
        policies: dict[str, Policy] | None = None,
        source=None,
        robot=None,
        library: dict | None = None,
        options: RuntimeOptions | None = None,
        jaw_feedforward: JawFeedforward | None = None,
    ):
        self.options = opt = options or RuntimeOptions()
        self.robot = robot = robot or load_robot()
        self.source = source or IdleSource()
        self.tasks = {k: load_task(t) for k, t in TASKS.items()}
        policies = dict(policies or {})
        for kind, p in policies.items():
            if p.kind != kind:
                raise PolicyError(f"a {p.kind} policy was given as the {kind} policy")
            self.tasks[kind] = task_config_of(p)
        sim = physics_settings(self.tasks)
        self.actuators = NativeActuators(robot, show_motor_spec(robot), decimation=sim.decimation)
        self.model = self.actuators.model
        set_solver_limits(self.model, sim.solver_iterations, sim.solver_ls_iterations)
        self.data = mujoco.MjData(self.model)
        self.dt = sim.decimation * self.model.opt.timestep
        self.generators = {
            k: build_generator(robot, k, self.tasks[k].reference, progress=False) for k in TASKS
        }
        self.views = {
            k: MujocoEnvView(
                robot, self.model, self.tasks[k], self.actuators, self.dt, self.generators[k]
            )
            for k in TASKS
        }
        self.stand_ins = []
        for kind in TASKS:
            if kind not in policies:
                policies[kind] = ReferenceStandIn.for_task(
                    TASKS[kind], robot, self.views[kind].layout
                )
                self.stand_ins.append(kind)
            meta = policies[kind].metadata
            meta.check_robot(robot)
            check_layout(self.views[kind].layout, meta.observation_terms, meta.task)
            check_term_scales(self.tasks[kind], meta.raw.get("observation_terms"), meta.task)
        self.policies = policies
        self.plan = plan_switch(self.generators["walk"], self.generators["stand"])
        self.neutral = {
            "torso_roll": float(self.plan.posture[0]),
            "torso_pitch": float(self.plan.posture[1]),
            "torso_yaw": float(self.plan.posture[2]),
            "torso_height": float(self.plan.posture[3]),
        }
        self.library = library if library is not None else load_library()
        self.engine = AnimationEngine(
            self.library,
            neutral=self.neutral,
            background=list(getattr(self.source, "background", [])),
        )
        maps = fit_show_maps(region_from_robot(robot))
        costume = CostumeModel() if opt.costume else None
        if opt.jaw_feedforward and jaw_feedforward is None:
            jaw_feedforward = calibrate_jaw(robot, costume or CostumeModel())
        self.show = ShowController(
            self.model,
            maps,
            ServoGains.from_robot(robot),
            feedforward=jaw_feedforward if opt.jaw_feedforward else None,
            costume=costume,
            decimation=self.actuators.decimation,
        )
        self.limiters = {
            k: RateLimiter(rates_for(k), self.dt, np.zeros(len(COMMAND_NAMES[k]))) for k in TASKS
        }
        self.torso = robot.body_id("torso")
        self.log = TickLog()
        self.timer = StageTimer(torch.device("cpu"), enabled=False)  # olaf.bench.runtime
        self.reset()

    # -----------------------------------------------------------------------------------------

    def reset(self) -> None:
        """Standing at the neutral pose, on the standing reference, path frame at the origin."""
        self.time = 0.0
        self.mode = "stand"
        self.pending: str | None = None
        self.blend: tuple[str, int] | None = None  # (outgoing kind, ticks left)
        self.fell = False
        self.switches: list[tuple[float, str]] = []
        self.phase = torch.zeros(1)
        self.path_frame = torch.zeros(1, 3)
        self.t_prev = -1e-9
        pose, _ = AnimationEngine(self.library, neutral=self.neutral).update(0.0, "stand")
        g = command_from_pose(pose, "stand")
        self.limiters["stand"].reset(g)
        self.limiters["walk"].reset(np.r_[g[:3], 0.0, 0.0, 0.0])
        view = self.views["stand"]
        ref = self.generators["stand"](self.path_frame, torch.tensor(g[None], dtype=torch.float32))
        qpos, qvel = view.state_on_reference(ref, self.path_frame)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:], self.data.qvel[:] = qpos, qvel
        mujoco.mj_forward(self.model, self.data)
        self.actuators.reset(self.data, target=ref.joint_pos[0].double().numpy())
        self.show.reset(self.data, show_targets_from_pose(pose))
        for v in self.views.values():
            v.actions.reset(torch.arange(1))
            v.contacts.clear()
        self.last_targets = ref.joint_pos[0].double().numpy()
        self.log = TickLog()

    # -----------------------------------------------------------------------------------------
    # One tick.

    def _handle_commands(self) -> list[EngineEvent]:
        events = []
        for c in self.source.commands(self.t_prev, self.time):
            if c.action == "play":
                events.append(self.engine.trigger(c.clip, self.time))
            elif c.action in ("walk", "stand"):
                if c.action != self.mode:
                    self.pending = c.action
                    events.append(EngineEvent(self.time, "switch_requested", c.action))
                else:
                    self.pending = None
            elif c.action == "background":
                self.engine.set_background(list(c.clips))
            elif c.action == "stop":
                events.append(EngineEvent(self.time, "stop"))
        return events

    def _command(self, pose: np.ndarray) -> np.ndarray:
        """g_t for the active policy: the engine's wish, overridden while a switch is pending,
        clipped to the policy's training range and rate-limited."""
        kind = self.mode
        g = command_from_pose(pose, kind)
        if kind == "stand" and self.pending == "walk":
            g[POSTURE_SLICE] = self.plan.posture  # steer to the posture walking starts from
        if kind == "walk" and self.pending == "stand":
            g[VELOCITY_SLICE] = 0.0  # slow down, then stop at a double support
        # the ranges the policy was trained on (its metadata), else its task's
        ranges = (
            self.policies[kind].metadata.raw.get("command_ranges")
            or self.tasks[kind].commands.ranges
        )
        lo = np.array([ranges[n][0] for n in COMMAND_NAMES[kind]])
        hi = np.array([ranges[n][1] for n in COMMAND_NAMES[kind]])
        return self.limiters[kind].step(np.clip(g, lo, hi))

    def _maybe_switch(self, g: np.ndarray, phase_prev: float) -> EngineEvent | None:
        if self.pending is None:
            return None
        if self.mode == "stand" and self.pending == "walk":
            if np.abs(g[POSTURE_SLICE] - self.plan.posture).max() > self.plan.tolerance:
                return None
            self.phase[:] = self.plan.phases[0]
            self.limiters["walk"].reset(np.r_[g[:3], 0.0, 0.0, 0.0])
            return self._switch_to("walk")
        if self.mode == "walk" and self.pending == "stand":
            if np.abs(g[VELOCITY_SLICE]).max() > 1e-3:
                return None
            hit = crossed(phase_prev, float(self.phase[0]), self.plan.phases)
            if hit is None:
                return None
            self.limiters["stand"].reset(np.r_[g[:3], self.plan.posture])
            return self._switch_to("stand")
        return None

    def _switch_to(self, kind: str) -> EngineEvent:
        old = self.mode
        self.mode, self.pending = kind, None
        n_blend = int(round(self.options.blend_s / self.dt))
        self.blend = (old, n_blend) if n_blend > 0 else None
        # the incoming policy sees the targets the robot was last given as its past actions
        meta = self.policies[kind].metadata
        a = (self.last_targets - meta.default_joint_pos) / meta.action_scale
        hist = self.views[kind].actions
        for buf in (hist.current, hist.previous, hist.before_previous):
            buf[0] = torch.as_tensor(a, dtype=torch.float32)
        self.switches.append((self.time, kind))
        return EngineEvent(self.time, "policy_switch", kind, f"from {old}")

    def _policy_targets(
        self, kind: str, g: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | PendingReference]:
        """(PD targets, reference joint positions) of one policy for the current state; the
        reference is left to the log (``PendingReference``) unless the policy or the harness
        reads it now."""
        view, policy = self.views[kind], self.policies[kind]
        view.path_frame = self.path_frame.clone()
        view.phase = self.phase.clone()
        view.commands.command[0] = torch.as_tensor(g, dtype=torch.float32)
        view.read(self.data)
        obs = view.observe()
        gen = self.generators[kind]
        # the reference one tick ahead: where the PD targets of this step should lead to
        phase_next = view.task_kind.next_phase(self.phase, self.dt, gen)
        inputs = (self.path_frame.clone(), view.commands.command.clone(), phase_next.clone())
        ref: np.ndarray | PendingReference = PendingReference(gen, *inputs)
        harness = self.options.harness and kind == self.mode
        if policy.reads_reference or harness:
            x = gen(*inputs)
            if harness:
                self._ref_torso_z = float(x.torso_pos_w[0, 2])
            ref = x.joint_pos[0].double().numpy()
        now = ref if isinstance(ref, np.ndarray) else None
        action = np.clip(
            policy(obs, reference=now), -policy.metadata.action_clip, policy.metadata.action_clip
        )
        view.actions.push(torch.as_tensor(action[None], dtype=torch.float32))
        return policy.targets(action), ref

    @torch.inference_mode()  # one world of small torch ops: no autograd bookkeeping
    def tick(self) -> TickOutput:
        timer = self.timer
        with timer("animation"):
            events = self._handle_commands()
            js = self.source.read(self.time)
            pose, clip_events = self.engine.update(self.time, self.mode, js)
            events += clip_events
            g = self._command(pose)
            phase_prev = getattr(self, "_phase_prev", float(self.phase[0]))
            switch = self._maybe_switch(g, phase_prev)
            if switch is not None:
                events.append(switch)
                g = self._command(pose)
        with timer("policy"):
            targets, ref = self._policy_targets(self.mode, g)
            if self.blend is not None:
                old, left = self.blend
                g_old = self.limiters[old].value
                if old == "walk":
                    g_old = np.r_[g_old[:3], 0.0, 0.0, 0.0]
                old_targets, _ = self._policy_targets(old, g_old)
                w = left / (round(self.options.blend_s / self.dt) + 1)
                targets = w * old_targets + (1 - w) * targets
                self.blend = (old, left - 1) if left > 1 else None
        self.last_targets = targets
        with timer("show_targets"):
            show_f = show_targets_from_pose(pose)
            self.show.set_targets(show_f)

        # physics: 12 substeps, backbone pipeline + show servos
        view = self.views[self.mode]
        with timer("physics"):
            view.contacts.clear()
            self.actuators.set_targets(targets)
            z_ref = self._ref_torso_z if self.options.harness else 0.0
            for k in range(self.actuators.decimation):
                self.actuators.before_substep(k, self.data)
                self.show.substep(k, self.data)
                if self.options.harness:
                    self._apply_harness(z_ref)
                mujoco.mj_step(self.model, self.data)
                self.actuators.after_substep(k, self.data)
            self.actuators.finish()
            # contacts of the last substep only (the policy does not observe them; logging does)
            view.contacts.accumulate(self.data)

        with timer("phase_path_frame"):  # walking also while a walk policy is fading out
            self._phase_prev = float(self.phase[0])
            view.path_frame, view.phase = self.path_frame.clone(), self.phase.clone()
            view.commands.command[0] = torch.as_tensor(g, dtype=torch.float32)
            view.advance(self.data)
            self.path_frame, self.phase = view.path_frame.clone(), view.phase.clone()

        with timer("record"):
            self._record(pose, g, show_f, targets, ref, events)
        if self._fallen() and not self.fell:
            self.fell = True
            events.append(EngineEvent(self.time, "fall"))
            self.log.events.append(events[-1])
        out = TickOutput(
            time=self.time,
            mode=self.mode,
            command=g.copy(),
            show_targets=self.show.functional_target.copy(),
            show_actuator_targets=self.show.target_new.copy(),
            pd_targets=np.asarray(targets).copy(),
            events=events,
        )
        self.t_prev = self.time
        self.time = round(self.time + self.dt, 9)
        return out

    def _apply_harness(self, z_ref: float) -> None:
        """Gantry springs on the torso (see RuntimeOptions.harness): height and uprightness."""
        o, d, b = self.options, self.data, self.torso
        R = d.xmat[b].reshape(3, 3)
        ux, uy = R[0, 2], R[1, 2]  # the torso's z axis; up x z_world turns it upright
        wx, wy, _ = R @ d.qvel[3:6]  # world angular velocity; yaw is left free
        d.xfrc_applied[b, 2] = o.harness_kz * (z_ref - d.xpos[b][2]) - o.harness_dz * d.qvel[2]
        d.xfrc_applied[b, 3] = o.harness_krot * uy - o.harness_drot * wx
        d.xfrc_applied[b, 4] = -o.harness_krot * ux - o.harness_drot * wy

    def _foot_vz(self) -> np.ndarray:
        """The soles' vertical speeds (world frame), as play logs them from the simulator."""
        v = np.zeros(6)
        out = np.zeros(2)
        for i, site in enumerate(self.robot.foot_site_ids):
            mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, site, v, 0)
            out[i] = v[5]
        return out

    def _fallen(self) -> bool:
        o = self.options
        return (
            _torso_up(self.data, self.torso) < o.fall_tilt_cos
            or self.data.xpos[self.torso][2] < o.fall_height
        )

    def _record(self, pose, g, show_f, targets, ref, events) -> None:
        L, d = self.log, self.data
        L.time.append(self.time)
        L.mode.append(self.mode)
        L.phase.append(float(self.phase[0]))
        L.command.append(np.pad(g, (0, 7 - len(g)), constant_values=np.nan))
        L.pose.append(pose)
        L.show_targets.append(self.show.functional_target.copy())
        L.show_actuator_targets.append(self.show.target_new.copy())
        L.show_q.append(d.qpos[self.show.qpos_adr].copy())
        L.pd_targets.append(np.asarray(targets).copy())
        L.reference_q.append(ref if isinstance(ref, PendingReference) else np.asarray(ref).copy())
        L.q.append(d.qpos[self.robot.qpos_ids("backbone")].copy())
        L.torso_pos.append(d.xpos[self.torso].copy())
        L.torso_up.append(_torso_up(d, self.torso))
        L.path_frame.append(self.path_frame[0].double().numpy())
        L.temperature.append(self.actuators.temperature[0].numpy().copy())
        L.foot_vz.append(self._foot_vz())
        L.xpos.append(d.xpos.copy())
        L.xquat.append(d.xquat.copy())
        L.events += events

    # -----------------------------------------------------------------------------------------

    def run(self, duration: float | None = None) -> RunSummary:
        """Tick until the show's end (or ``duration`` s, or a fall); returns a summary."""
        duration = duration if duration is not None else getattr(self.source, "duration", 10.0)
        n = int(round(duration / self.dt))
        t0 = time.perf_counter()
        for _ in range(n):
            events = self.tick().events
            if any(e.type == "stop" for e in events):
                break
            if self.fell and self.options.stop_on_fall:
                break
            if self.options.realtime:
                ahead = self.time - (time.perf_counter() - t0)
                if ahead > 0:
                    time.sleep(ahead)
        wall = time.perf_counter() - t0
        return RunSummary(
            sim_seconds=self.time,
            wall_seconds=wall,
            ticks=len(self.log.time),
            fell=self.fell,
            switches=list(self.switches),
            events=list(self.log.events),
        )


_JAW_CACHE: dict = {}


def calibrate_jaw(robot, costume: CostumeModel) -> JawFeedforward:
    """The jaw feedforward from holding torques measured on the bench (cached per process)."""
    key = (robot.content_hash(), costume)
    if key not in _JAW_CACHE:
        angles = np.linspace(0.01, 0.59, 15)  # the jaw's range, clear of its hard stops
        q, tau = measure_jaw_holding_torque(robot, costume, angles)
        _JAW_CACHE[key] = fit_jaw_feedforward(q, tau)[0]
    return _JAW_CACHE[key]


__all__ = [
    "CHANNEL_INDEX",
    "RunSummary",
    "Runtime",
    "RuntimeOptions",
    "TickLog",
    "TickOutput",
    "calibrate_jaw",
]

"""OlafEnv: the step loop that ties the simulator, the animation reference and the managers.

One ``step(action)`` is one 50 Hz policy step, read top to bottom:

1. a_t becomes backbone PD targets around the default pose; disturbance wrenches are applied.
2. The simulator runs 12 physics substeps at 600 Hz (first-order hold, low-pass, PD, thermal
   model and per-substep accumulators inside).
3. The gait phase and the path frame advance (walking integrates the commanded path velocity,
   standing converges to the feet; both stay near the torso).
4. The measured state is read and expressed relative to the path frame; the reference
   x_t = f(p_PF, g_t, phi_t) is evaluated for the same instant.
5. Terminations and rewards; then commands resample and g_t moves toward its target (after the
   reward, so the policy sees a new g_t before it is scored on it); resets of finished worlds
   (events, new commands, a random phase, a start on the reference), interval events,
   observations.

No Python loop runs over worlds. Everything is batched torch on the simulator's device, and the
step never synchronises the host with the device: finished worlds are reset by mask (the reset
values are computed for every world and the ``done`` mask selects, see ``olaf.worlds``),
interval events fire by mask, episode statistics go into a device ring buffer
(``olaf.episode_log``), and the simulator's overflow check runs every ``health_check_every``
steps, or, in training, once per PPO iteration (``health_check_every=0``; see ``check_health``).
``olaf.profiling.no_host_sync`` checks this in the tests and the benchmark.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable

import torch

from olaf import worlds as W
from olaf.actuators import action_to_target
from olaf.config import ConfigError
from olaf.episode_log import EpisodeLog
from olaf.kinds import task_kind
from olaf.managers.command import CommandManager
from olaf.managers.event import EventManager
from olaf.managers.observation import ObservationManager
from olaf.managers.reward import RewardManager
from olaf.managers.termination import TerminationManager
from olaf.profiling import StageTimer
from olaf.reference.generator import Reference
from olaf.robot import load_robot
from olaf.sim import default_device
from olaf.sim.backends import make_simulator
from olaf.starts import draw_starts, refill_start_pool, state_on_reference
from olaf.state import RobotState, measure_state
from olaf.step_graph import StepGraph
from olaf.tasks import TaskCfg, load_task
from olaf.terrain import Terrain
from olaf.world_buffers import ActionHistory, JointIndex, Privileged, Wrenches


def _untimed(stage: str):
    return contextlib.nullcontext()


class OlafEnv:
    """Batched Olaf task (standing or walking) built from a TaskCfg.

    health_check_every: policy steps between the simulator's buffer-overflow checks (one host
        sync each; 0: never inside ``step``, the caller runs ``check_health`` itself, as the
        training runner does once per iteration). The default suits play, evaluation and
        scripts, where one sync every second of simulated time costs nothing.
    episode_log_size: finished episodes the ``Episode_*`` logs average over (``EpisodeLog``).
    reset_by_mask: how ``step`` resets its finished worlds. True: by the done mask, every step,
        computing reset values for all worlds (no host sync; a GPU does this in the batch).
        False: by the indices of the finished worlds, skipping steps where none finished (one
        host sync, free on the CPU, where a mask reset of all worlds would cost more than the
        physics). None: the task config's ``sim.reset_by_mask``, whose None means by mask
        on CUDA, by index on the CPU.
    """

    def __init__(
        self,
        cfg: TaskCfg,
        num_envs: int | None = None,
        device: str | None = None,
        robot=None,
        health_check_every: int = 50,
        episode_log_size: int = 100,
        reset_by_mask: bool | None = None,
        keep_final_obs: bool = False,
    ):
        self.cfg = cfg
        self.terrain = Terrain(cfg.terrain)
        self.robot = self.terrain.apply(robot or load_robot())
        device = device or (default_device() if cfg.sim.device == "auto" else cfg.sim.device)
        source = "num_envs (play.py and olaf.eval: --worlds)"
        if num_envs is None:
            source = "sim.num_envs_cpu" if device == "cpu" else "sim.num_envs"
            num_envs = cfg.sim.num_envs_cpu if device == "cpu" else cfg.sim.num_envs
        if int(num_envs) < 1:
            raise ConfigError(f"{source}={num_envs}: expected at least 1 world")
        self.num_envs = int(num_envs)
        torch.manual_seed(cfg.sim.seed)

        try:
            self.sim = make_simulator(
                cfg.sim, self.robot, self.num_envs, device, check_every=health_check_every
            )
        except ValueError as e:  # a setting out of range: one line that names it
            raise ConfigError(str(e)) from None
        self.device = self.sim.torch_device
        self.terrain.sample_offsets(self.device)  # made before the step: no host copy in it
        if reset_by_mask is None:
            reset_by_mask = cfg.sim.reset_by_mask
        self.reset_by_mask = self.device.type == "cuda" if reset_by_mask is None else reset_by_mask
        self.dt = self.sim.dt
        self.max_episode_steps = int(round(cfg.episode_length_s / self.dt))
        self.kind = cfg.kind  # its name; ``task_kind`` does what differs between kinds
        self.task_kind = task_kind(cfg.kind)

        r, dev = self.robot, self.device
        self.index = JointIndex(r, dev)
        self.num_actions = len(r.groups["backbone"])
        self.q_default = torch.tensor(
            r.default_joint_pos("backbone"), dtype=torch.float32, device=dev
        )
        scale = torch.full((self.num_actions,), cfg.actions.scale_legs, device=dev)
        scale[self.index.neck] = cfg.actions.scale_neck
        self.action_scale = scale
        self.joint_limits = torch.tensor(r.joint_range("backbone"), dtype=torch.float32, device=dev)
        self.backbone_qpos = torch.tensor(r.qpos_ids("backbone"), device=dev)
        # the show joints' pose of every start (made here: a host copy inside the step would sync)
        self.stand_qpos = torch.tensor(r.keyframe_qpos("stand"), dtype=torch.float32, device=dev)
        self.backbone_dof_ids = torch.tensor(r.dof_ids("backbone"), device=dev)
        self.foot_sites = torch.tensor(r.foot_site_ids, device=dev)
        self.foot_bodies = torch.tensor(r.foot_body_ids, device=dev)
        # sole site orientation in its foot body (the right foot body is turned by half a turn)
        self.foot_site_quat = torch.tensor(
            r.model.site_quat[r.foot_site_ids], dtype=torch.float32, device=dev
        )
        self.friction_geom_ids = torch.tensor(
            [r.floor_geom_id, *r.foot_geom_ids("left"), *r.foot_geom_ids("right")], device=dev
        )
        self.torso_body = r.body_id("torso")
        # critic scale of the torso wrench: pushes are ~100 N and ~10 N m
        self.wrench_scale = torch.tensor([100.0] * 3 + [10.0] * 3, device=dev)
        # The thermal CBF's dT/dt comes from the nominal model (Table I), whatever the
        # randomized plant of a world: gamma_T = 0.312 is feasible at the 85 degC clip for it.
        self.thermal_model = {
            k: self.sim.field_default(f"thermal_{k}") for k in ("alpha", "beta", "T_ambient")
        }

        self.reference = self.task_kind.build_generator(r, cfg.reference, device=dev)
        self.commands = CommandManager(cfg.commands, self.task_kind, self.num_envs, dev)
        self.actions = ActionHistory(self.num_envs, self.num_actions, dev)
        self.wrenches = Wrenches(r, self.num_envs, dev)
        self.privileged = Privileged(self.num_envs, self.num_actions, dev, friction=1.0)
        self.episode_step = torch.zeros(self.num_envs, dtype=torch.long, device=dev)
        self.phase = torch.zeros(self.num_envs, device=dev)
        self.path_frame = torch.zeros(self.num_envs, 3, device=dev)
        self.qd_previous = torch.zeros(self.num_envs, self.num_actions, device=dev)
        self._steps_since_inertia = 0  # policy steps since the inverse weights were recomputed
        self._inertia_stale = False  # a reset since then skipped them (by mask: every step)

        self.events = EventManager(cfg.events, self)
        self.terminations = TerminationManager(cfg.terminations, self)
        # managers whose terms may keep state per world, reset with their worlds (the reward
        # manager's are reset with its episode sums; the observations join once built)
        self._term_state: list[TerminationManager | ObservationManager] = [self.terminations]
        self.rewards = RewardManager(cfg.rewards, self, cfg.only_positive_rewards)
        self.episode_log = EpisodeLog(
            self.rewards.episode_log_keys + self.terminations.episode_log_keys,
            episode_log_size,
            dev,
        )
        self.extras: dict = {"log": {}}
        self.timer = StageTimer(self.device, enabled=False)  # benchmarks switch it on

        self.step_graph = None  # with sim.cuda_graph (below)
        # extras["final_obs"]: the observation every world ended on, as gymnasium's same-step
        # autoreset hands it out (olaf.gym); one more observation per step, so off for training
        self.keep_final_obs = keep_final_obs
        self._start_pool = None
        self._steps_since_pool = 0
        all_ids = torch.arange(self.num_envs, device=dev)
        self.events.apply("startup", all_ids)
        self._reset_start_compiled: Callable | None = None  # with sim.compile (below)
        # the state the policy sees and the reference x_t: made by the first reset, below
        self.state: RobotState | None = None
        self.ref: Reference | None = None
        self.reset_worlds(all_ids)
        if cfg.sim.reset_pool_every and self.reset_by_mask:
            self._start_pool = draw_starts(self, self.num_envs)
        self.observations = ObservationManager(cfg.observations, self)
        self._term_state.append(self.observations)
        self._managers, self._observe = self.managers_step, self.observations.compute
        if cfg.sim.compile:
            # fixed shapes: one graph each, compiled at the first step (dynamo guards on the
            # config values the managers branch on, so a changed weight recompiles). Every env
            # of a process shares one cache per function (8 entries by default, then dynamo
            # falls back to eager without a word): leave room for several envs and stage timers.
            dynamo_cfg = torch._dynamo.config
            dynamo_cfg.recompile_limit = max(dynamo_cfg.recompile_limit, 64)
            self._managers = torch.compile(self.managers_step, dynamic=False)
            self._observe = torch.compile(self.observations.compute, dynamic=False)
            # (what follows the simulator's reset stays eager: compiled, its graph was handed
            # tensors of the wrong rank after a compiled managers step, torch 2.13)
            self._reset_start_compiled = torch.compile(self._reset_start, dynamic=False)
        self.obs = self.observations.compute()
        if self._use_cuda_graph(cfg.sim.cuda_graph):
            self.step_graph = StepGraph(self)

    # -----------------------------------------------------------------------------------------
    # The step.

    def step(self, action: torch.Tensor):
        """One policy step: (obs, reward, terminated, truncated, extras).

        With ``sim.cuda_graph`` it replays the recorded step (``olaf.step_graph``); the host
        work after it (inverse-weight schedule, overflow check) is the same either way."""
        if self.step_graph is not None:
            out = self.step_graph.replay(action)
        else:
            out = self.step_body(action)
        self.after_step()
        return out

    def step_body(self, action: torch.Tensor):
        """The device work of a step, read top to bottom; no host sync, no host-side state."""
        timer = self.timer
        with timer("actions"):
            a = action.to(self.device).clamp(-self.cfg.actions.clip, self.cfg.actions.clip)
            self.actions.push(a)
            a = self.actions.current  # a non-finite action held at the last one
            wrench = self.wrenches.total(self.dt)
            self.sim.set_external_wrench(
                self.wrenches.disturbance_bodies, wrench[..., :3], wrench[..., 3:]
            )
        with timer("physics"):
            self.sim.advance(action_to_target(a, self.q_default, self.action_scale))
            self.episode_step += 1

        if not self.cfg.sim.compile:
            terminated, truncated, reward = self._managers()  # times its own stages
        else:
            with timer("managers_compiled"):  # one compiled graph: its stages are fused
                terminated, truncated, reward = self._managers()
        done = terminated | truncated
        self.extras = {"log": {}, "time_outs": truncated}
        with timer("resets"):
            # By mask: every step, whether or not a world finished, with no host sync. By index
            # (CPU): only the finished worlds, and nothing when none did.
            finished = done if self.reset_by_mask else done.nonzero().squeeze(-1)
            if self.keep_final_obs:  # the finished worlds' last observation, before the reset
                self.extras["final_obs"] = self._observe()
            returns = self.rewards.episode_returns(self.cfg.episode_length_s)
            self.episode_log.add(done, torch.cat((returns, self.terminations.episode_flags()), 1))
            self.extras["log"].update(self.episode_log.means())
            if self.reset_by_mask or len(finished):
                exact = self.cfg.sim.inertia_constants_every == 0
                self.rewards.reset(finished)
                self._reset(finished, inertia=exact)
                if not self.reset_by_mask:  # by index the host knows a reset ran (never recorded)
                    self._mark_inertia(exact)
        with timer("events"):
            self.events.step(self.dt)
        with timer("observations"):
            self.obs = self._observe()
        return self.obs, reward, terminated, truncated, self.extras

    def after_step(self) -> None:
        """The host side of a step: the inverse-weight schedule (it only changes what the next
        physics step reads) and the simulator's step count and periodic overflow check."""
        if self.reset_by_mask:  # the step reset by mask, as every step does
            self._mark_inertia(exact=self.cfg.sim.inertia_constants_every == 0)
        self._refresh_inertia_on_schedule()
        if self._start_pool is not None:
            self._steps_since_pool += 1
            if self._steps_since_pool >= self.cfg.sim.reset_pool_every:
                self._refresh_start_pool()
                self._steps_since_pool = 0
        self.sim.count_step()

    def _use_cuda_graph(self, wanted: bool) -> bool:
        if not wanted:
            return False
        if self.device.type != "cuda":
            raise ConfigError(
                f"sim.cuda_graph=true needs a CUDA device, not {self.device} (sim.cuda_graph=false)"
            )
        if not self.reset_by_mask:
            raise ConfigError("sim.cuda_graph=true needs sim.reset_by_mask (a graph has no branch)")
        return True

    def managers_step(self):
        """What follows physics, up to the resets: pure torch (``sim.compile`` compiles it, and
        then times it as one stage: its stages are fused)."""
        timer = self.timer if not self.cfg.sim.compile else _untimed
        with timer("path_frame"):
            self.advance_phase_and_path_frame()
        with timer("state"):
            self.read_state()
        with timer("reference"):
            c = self.commands
            self.ref = self.reference(self.path_frame, c.command, self.phase, g_rate=c.rate)
        with timer("terminations_rewards"):
            terminated, truncated = self.terminations.compute()
            # a diverged world's state is garbage: it ends, and its reward is 0, never NaN
            reward = self.rewards.compute(valid=~(self.sim.views.diverged | self.actions.invalid))
        with timer("commands"):
            # After the reward: a new g_t is first seen by the policy (this step's observation),
            # then moves the path frame and the reference of the next step. Resampled before
            # the reward, it would score the step against a command the policy never saw.
            self.commands.step(self.dt)
        return terminated, truncated, reward

    def advance_phase_and_path_frame(self) -> None:
        """The gait phase and the path frame after the physics step, as the task kind moves
        them (walking: the phase advances and the frame follows g_t's path velocity; standing:
        the frame follows the feet)."""
        kind = self.task_kind
        self.phase = kind.next_phase(self.phase, self.dt, self.reference)
        self.path_frame = kind.step_path_frame(self)

    def read_state(self) -> None:
        """The measured state of every world after a step (``self.state``, ``olaf.state``)."""
        self.state = measure_state(self)
        self.qd_previous = self.state.qd.clone()

    # -----------------------------------------------------------------------------------------
    # Resets.

    def reset_worlds(self, env_ids: torch.Tensor, inertia: bool = True) -> None:
        """Randomize, draw a command and a phase, and start the worlds on the reference.

        ``env_ids``: indices (scripts, evaluation, tests), or a bool mask over all worlds (the
        step): then every value is computed for all worlds and the mask selects where it lands
        (``olaf.worlds``), with no host sync; worlds outside it are left exactly as they were.
        On a GPU this costs about the same for 8192 worlds as for a few (launch-bound).
        """
        self._reset(env_ids, inertia)
        self._mark_inertia(exact=inertia)
        if self.step_graph is not None:
            self.step_graph.pin()  # a reset between replays: its state where the graph reads

    def restart(self) -> dict[str, torch.Tensor]:
        """Every world starts a new episode: the episode sums and the episode log start again,
        and ``obs`` shows the new starts (new tensors: the last step's stay as they were; a
        recorded step copies these into its buffers at its next replay). Returns ``obs``."""
        all_ids = torch.arange(self.num_envs, device=self.device)
        self.rewards.reset(all_ids)
        self.episode_log.clear()
        self.reset_worlds(all_ids)
        self.obs = self.observations.compute()
        return self.obs

    def _reset(self, env_ids: torch.Tensor, inertia: bool) -> None:
        """``reset_worlds``' device work (what the step records), without host-side state."""
        sel = W.as_selection(env_ids, self.num_envs, self.device)
        # sim.compile: by mask (fixed shapes) the torch work before the simulator's reset is
        # compiled; by index the count varies, so it stays eager
        compiled = self._reset_start_compiled
        start = compiled if compiled is not None and W.is_mask(sel) else self._reset_start
        qpos, qvel, temperature, ref = start(sel)
        # Once for all the inertial fields the events changed: mjw.set_const for all worlds, one
        # replayed graph. Subtree masses always; the inverse weights (a few hundred launches,
        # about a third of the physics of a step) only if ``inertia``: the step passes False and
        # refreshes them every sim.inertia_constants_every steps instead (see ``step``).
        self.sim.update_constants(inertia=None if inertia else False)  # None: the sim's own
        self.sim.reset(sel, qpos=qpos, qvel=qvel, temperature=temperature)
        self._reset_finish(sel, qpos, qvel, ref)

    def _mark_inertia(self, exact: bool) -> None:
        """After a reset: exact inverse weights for every world restart the schedule; else the
        reset worlds run on stale ones until ``_refresh_inertia_on_schedule``."""
        if exact:
            self._steps_since_inertia, self._inertia_stale = 0, False
        else:
            self._inertia_stale = True

    def _refresh_inertia_on_schedule(self) -> None:
        """The inverse weights after resets that skipped them, every sim.inertia_constants_every
        steps. At thousands of worlds some world resets on nearly every step, and recomputing
        them costs about a third of the physics of a step (on the CPU). A world reset in between
        runs on stale weights for at most that many steps (0.5 s); they only scale contact
        softness, and a test shows this moves 0.5 s of standing by < 1 mm."""
        every = self.cfg.sim.inertia_constants_every
        self._steps_since_inertia += 1
        if every and self._steps_since_inertia >= every and self._inertia_stale:
            self.sim.update_constants()
            self._steps_since_inertia, self._inertia_stale = 0, False

    def _refresh_start_pool(self) -> None:
        """New draws for every world, written into the pool's tensors in place (a recorded step
        reads them where they are)."""
        assert self._start_pool is not None  # (sim.reset_pool_every)
        refill_start_pool(self._start_pool, draw_starts(self, self.num_envs))

    def _reset_start(self, sel):
        """Randomize, draw command, phase and path frame, and the start state on the reference."""
        self.events.apply("reset", sel)
        if self._start_pool is not None and W.is_mask(sel):
            draws = self._start_pool  # drawn for every world beforehand (sim.reset_pool_every)
        else:
            draws = draw_starts(self, W.count(sel))
        self.commands.start(sel, draws["command"], draws["hold"])
        W.assign(self.phase, sel, draws["phase"])
        W.assign(self.path_frame, sel, draws["frame"])
        # the initial_temperatures event wrote the start temperatures
        temperature = W.take(self.sim.views.temperature, sel).clone()
        return draws["qpos"], draws["qvel"], temperature, draws["ref"]

    def _reset_finish(self, sel, qpos, qvel, ref) -> None:
        """After the simulator's reset: histories, clocks, and the state the policy sees."""
        # the actuators hold the start pose: that is the action history the policy sees
        held = (qpos[:, self.backbone_qpos] - self.q_default) / self.action_scale
        self.actions.reset(sel, held)
        self.wrenches.reset(sel)
        self.events.reset_clocks(sel)
        for manager in self._term_state:
            manager.reset(sel)
        W.assign(self.episode_step, sel, 0)
        W.assign(self.qd_previous, sel, qvel[:, self.backbone_dof_ids])
        before = self.state  # None at construction
        self.read_state()
        assert self.state is not None
        # no substep has run since the reset cleared the simulator's contact flags: the start
        # stands on the reference's feet, and that is what the first observation shows
        W.assign(self.state.foot_contact, sel, ref.contact > 0.5)
        if before is not None:  # the other worlds keep this step's acceleration (not qd - qd = 0)
            W.assign(before.qdd, sel, W.take(self.state.qdd, sel))
            self.state.qdd = before.qdd
        self._store_reference(sel, ref)

    def _store_reference(self, env_ids: torch.Tensor, ref) -> None:
        """Put the reset worlds' x_t into ``self.ref``: the other worlds' reference is current
        already (with indices the generator ran for the reset worlds only)."""
        if self.ref is None:  # construction: every world was just reset
            self.ref = ref
            return
        for f in dataclasses.fields(ref):
            W.assign(getattr(self.ref, f.name), env_ids, getattr(ref, f.name))

    def check_health(self) -> torch.Tensor:
        """The simulator's buffer and health check (one host sync): raises
        SimulationOverflowError if a contact or constraint buffer overflowed since construction;
        returns the diverged worlds' mask. ``step`` runs it every ``health_check_every`` steps;
        with 0 the caller must (the training runner does once per iteration, so an overflow is
        caught at the end of the iteration it happened in, before that iteration is logged or
        saved)."""
        return self.sim.check()

    def reference_to_state(self, ref, frame) -> tuple[torch.Tensor, torch.Tensor]:
        """MuJoCo qpos, qvel of the robot exactly on the reference (``olaf.starts``)."""
        return state_on_reference(self, ref, frame)

    # -----------------------------------------------------------------------------------------

    def terrain_height_samples(self) -> torch.Tensor:
        """Heights of the terrain at a small grid under the torso and each foot, minus the
        torso height: what a height scanner would give the critic."""
        assert self.state is not None  # measured since the first reset
        pts = torch.cat(
            (self.state.torso_pos_w[:, None, :2], self.state.foot_pos_w[..., :2]), dim=1
        )
        grid = self.terrain.sample_offsets(self.device)  # (k, 2)
        xy = (pts[:, :, None, :] + grid[None, None]).reshape(self.num_envs, -1, 2)
        return self.terrain.height_at(xy) - self.state.torso_pos_w[:, 2:3]

    def set_command(self, env_ids, g: torch.Tensor):
        """Scripted g_t (play, evaluation): g_t is ``g`` at once and held, and the observation
        the policy acts on next already shows it (returned), as a resampled command is shown
        before it is scored."""
        self.commands.set(env_ids, g)
        self.obs = self.observations.compute()
        return self.obs

    def tracking_error(self) -> torch.Tensor:
        """Mean absolute backbone joint-tracking error per world (rad): the paper's metric."""
        assert self.state is not None and self.ref is not None  # since the first reset
        return (self.state.q - self.ref.joint_pos).abs().mean(dim=1)

    def reference_action(self) -> torch.Tensor:
        """The action that puts the backbone's PD targets on the current reference pose,
        clipped as ``step`` clips actions: the reference played into the PD, no feedback."""
        assert self.ref is not None  # since the first reset
        a = (self.ref.joint_pos - self.q_default) / self.action_scale
        return a.clamp(-self.cfg.actions.clip, self.cfg.actions.clip)

    def observation_dims(self) -> dict[str, int]:
        return self.observations.dims()

    def close(self) -> None:
        pass


def make_env(task: str | TaskCfg, overrides=(), **kwargs) -> OlafEnv:
    cfg = task if isinstance(task, TaskCfg) else load_task(task, overrides)
    return OlafEnv(cfg, **kwargs)


__all__ = ["OlafEnv", "RobotState", "make_env"]

"""Batched MuJoCo-Warp simulator of Olaf: one compiled model, ``num_worlds`` worlds.

One ``step`` is one policy step (50 Hz): ``decimation`` = 12 substeps at 600 Hz of

    actuator pipeline (hold, low-pass, PD, limits, thermal) -> mjw.step -> per-substep accumulators

followed by a kinematics refresh so positions and velocities seen by torch match the new state.
The whole loop is recorded once as a graph (``wp.ScopedCapture``; a CUDA graph on GPUs, Warp's
API capture on the CPU device) and replayed: no host synchronisation inside a step. Everything the
graph touches is allocated here once; torch sees it through zero-copy views (``views``,
``accum``). Write into those tensors, never rebind the warp arrays behind them.

Timing of what the accumulators see. mjw.step evaluates positions, contacts and body velocities
at the start of a substep and then integrates, so after substep k the contacts and ``cvel`` are
those of the state before that substep (one substep behind qpos/qvel). Contact flags therefore
cover the states at substeps 0..11 of the policy step. Foot velocities are read after substeps
1..11 and once more after the final refresh, so the 12 velocity changes of a policy step are
exactly v(t_1) - v(t_0) ... v(t_12) - v(t_11), none lagging into the next step.
"""

from __future__ import annotations

import contextlib
import copy
import gc
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import mujoco_warp as mjw
import numpy as np
import torch
import warp as wp

from olaf import worlds as W
from olaf.actuators import (
    DECIMATION,
    LOWPASS_CUTOFF_HZ,
    PARAM_NAMES,
    ActuatorIndex,
    ActuatorPipeline,
    pipeline_params,
)
from olaf.config import ConfigError
from olaf.sim import kernels
from olaf.sim.base import SimulatorBase, set_solver_limits
from olaf.sim.fields import DEFAULT_RANDOMIZED, batch_sizes, set_const_groups

# Overflow bits that mean "a buffer was too small": the results are wrong, so they raise.
_BUFFER_OVERFLOWS = {
    mjw.OverflowType.NEFC: "njmax (constraint rows per world)",
    mjw.OverflowType.NJMAX_NNZ: "njmax (constraint Jacobian non-zeros follow njmax)",
    mjw.OverflowType.BROADPHASE: "nconmax (contacts per world; one buffer holds nconmax x nworld)",
    mjw.OverflowType.NARROWPHASE: "nconmax (contacts per world; one buffer holds nconmax x nworld)",
    mjw.OverflowType.CCD: "nconmax (convex collision contacts)",
}
# Device printfs: only the contact-buffer ones, which world 0 alone prints. The others print once
# per world per substep (thousands of lines); their bits are set anyway and ``check`` reports them.
# The solver's iteration limits are reached routinely with few iterations: not an error.
_WARN_OVERFLOW = int(mjw.OverflowType.BROADPHASE | mjw.OverflowType.NARROWPHASE)


class SimulationOverflowError(ConfigError):
    """A contact or constraint buffer overflowed; the message names the setting to raise (a
    ``ConfigError``: the commands report it as one line, as any other setting out of range)."""


def default_device() -> str:
    """'cuda:0' when Warp sees a GPU, else Warp's CPU device."""
    return "cuda:0" if wp.is_cuda_available() else "cpu"


def _default_nconmax(robot) -> int:
    """Contacts one world can make at most: each foot sphere with the floor and with the other
    foot's spheres, plus 2 per termination shell on the floor (a capsule lying flat). Contacts of
    all worlds share one buffer of nconmax x num_worlds, so this is also a generous average."""
    left, right = len(robot.foot_geom_ids("left")), len(robot.foot_geom_ids("right"))
    return left + right + left * right + 2 * len(robot.termination_geom_ids)


def _default_njmax(model: mujoco.MjModel, nconmax: int) -> int:
    """Constraint rows: per contact 2 (condim - 1) for pyramidal cones (condim for elliptic), a
    friction-loss row per dof, and a limit row per joint."""
    condim = int(model.geom_condim.max())
    pyramidal = model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    per_contact = 2 * (condim - 1) if pyramidal and condim > 1 else condim
    return per_contact * nconmax + model.nv + model.njnt


@dataclass
class SimViews:
    """Zero-copy torch views of the simulator state (world-major, SI units, MuJoCo conventions)."""

    qpos: torch.Tensor  # (nworld, nq)
    qvel: torch.Tensor  # (nworld, nv)
    ctrl: (
        torch.Tensor
    )  # (nworld, nu): backbone = torque written by the pipeline, show = servo targets
    show_targets: torch.Tensor  # (nworld, 10) view into ctrl: the show-function servo targets (rad)
    act: torch.Tensor
    xpos: torch.Tensor  # (nworld, nbody, 3)
    xquat: torch.Tensor  # (nworld, nbody, 4) w, x, y, z
    xmat: torch.Tensor  # (nworld, nbody, 3, 3)
    xipos: torch.Tensor
    site_xpos: torch.Tensor
    subtree_com: torch.Tensor  # (nworld, nbody, 3)
    cvel: (
        torch.Tensor
    )  # (nworld, nbody, 6): [omega; v] of each body at subtree_com of its root, world axes
    sensordata: torch.Tensor
    xfrc_applied: torch.Tensor  # (nworld, nbody, 6): [force; torque] at the body's CoM, world axes
    qfrc_applied: torch.Tensor
    time: torch.Tensor
    # Contacts of the last substep, all worlds in one buffer; valid rows are the first nacon[0].
    nacon: torch.Tensor
    contact_worldid: torch.Tensor
    contact_geom: torch.Tensor
    contact_dist: torch.Tensor
    contact_pos: torch.Tensor
    contact_frame: torch.Tensor
    # Actuator pipeline state (nworld, 15), backbone order.
    q_target: torch.Tensor  # the new policy targets (write with set_targets)
    q_target_prev: torch.Tensor
    filtered_target: torch.Tensor
    temperature: torch.Tensor  # degC
    # Health: sticky per world until reset.
    diverged: torch.Tensor  # (nworld,) bool
    diverged_step: torch.Tensor  # (nworld,) int: value of step_count when it was flagged
    step_count: torch.Tensor  # (1,) int: policy steps since construction


@dataclass
class StepAccumulators:
    """Quantities gathered over the substeps of the last policy step (torch views)."""

    foot_dvz_sq: torch.Tensor  # (nworld, 2) left, right: sum over substeps of dv_z^2 (m^2/s^2)
    foot_dvz_sq_clipped: torch.Tensor  # (nworld, 2): sum of min(dv_z^2, dv_max^2)
    foot_vz: torch.Tensor  # (nworld, 2): sole vertical velocity at the end of the step
    foot_contact: torch.Tensor  # (nworld, 2) bool: foot touched the ground in any substep
    foot_foot_contact: torch.Tensor  # (nworld,) bool: the feet touched each other in any substep
    termination_contact: torch.Tensor  # (nworld,) bool: a termination body touched the ground
    torque: torch.Tensor  # (nworld, 15): applied torque of the last substep
    torque_sq_mean: torch.Tensor  # (nworld, 15): mean over the 12 substeps of tau^2
    temperature_rate: torch.Tensor  # (nworld, 15): (T_end - T_start) / policy dt


class Simulator(SimulatorBase):
    """``num_worlds`` Olaf worlds in MuJoCo-Warp with the actuator pipeline in the substep loop.

    Args:
        robot: ``olaf.robot.Robot`` (its compiled model is copied, not modified).
        num_worlds: parallel worlds, one compiled model.
        device: warp device, 'cuda:0' or 'cpu'; default cuda when present.
        nconmax, njmax: contact and constraint-row buffers per world (defaults from the robot);
            an overflow raises SimulationOverflowError from ``check`` naming the one to raise.
        decimation: physics substeps per ``step`` (12: 600 Hz physics, 50 Hz policy).
        lowpass_cutoff_hz: the pipeline's target filter (None: no filter).
        randomized_fields: MuJoCo model fields given one value per world (see sim.fields).
        impact_dv_max: saturation of the per-substep foot velocity change (m/s).
        qvel_limit: |qvel| above this flags a world as diverged.
        use_graph: record the step as a graph (CUDA graph; Warp's API capture on CPU, which
            replays bitwise like plain launches and is ~25x faster there).
        check_every: policy steps between automatic overflow checks (one host sync); 0: never
            inside ``step``, the caller runs ``check`` (training: once per PPO iteration).
        inertia_constants: recompute constraint inverse weights after inertia changes.
        init_key: keyframe the worlds start in.
        solver_iterations, solver_ls_iterations: the constraint solver's limits (None: the
            model's).
    """

    backend = "warp"

    def __init__(
        self,
        robot,
        num_worlds: int,
        device: str | None = None,
        nconmax: int | None = None,
        njmax: int | None = None,
        decimation: int = DECIMATION,
        lowpass_cutoff_hz: float | None = LOWPASS_CUTOFF_HZ,
        randomized_fields: tuple[str, ...] = DEFAULT_RANDOMIZED,
        impact_dv_max: float = 1.0,
        qvel_limit: float = 1.0e3,
        use_graph: bool = True,
        check_every: int = 50,
        inertia_constants: bool = True,
        init_key: str = "stand",
        solver_iterations: int | None = None,
        solver_ls_iterations: int | None = None,
    ):
        self.robot = robot
        self.num_worlds = int(num_worlds)
        self.device = wp.get_device(device or default_device())
        self.torch_device = torch.device(
            "cpu" if self.device.is_cpu else f"cuda:{self.device.ordinal}"
        )
        self.decimation = int(decimation)
        self.physics_dt = float(robot.model.opt.timestep)
        self.dt = self.physics_dt * self.decimation
        self.qvel_limit = float(qvel_limit)
        self.check_every = int(check_every)  # policy steps between automatic overflow checks
        self.inertia_constants = bool(inertia_constants)
        self._host_steps = 0
        self.recording = False  # inside a larger capture (external_capture): launch, no replay
        self._ids_cache: dict[tuple[int, ...], torch.Tensor] = {}
        self.nconmax = int(nconmax if nconmax is not None else _default_nconmax(robot))
        self.njmax = int(njmax if njmax is not None else _default_njmax(robot.model, self.nconmax))

        # A private copy of the compiled model for the device. The pipeline's clip is the torque
        # limit; MuJoCo's ctrlrange clamp would cut randomized limits above nominal and desync
        # the torque the thermal model integrates, so it is off for the backbone here.
        mjm = copy.copy(robot.model)
        self.backbone = ActuatorIndex.from_robot(robot)
        mjm.actuator_ctrllimited[self.backbone.ctrl_adr] = 0
        set_solver_limits(mjm, solver_iterations, solver_ls_iterations)
        self.mj_model = mjm
        # Initial data without contacts or constraints (kinematics only): buffer sizes are checked
        # where they matter, in the step (see check), not against one keyframe's contacts.
        self._mjd0 = mujoco.MjData(mjm)
        mujoco.mj_resetDataKeyframe(mjm, self._mjd0, mjm.key(init_key).id)
        mujoco.mj_kinematics(mjm, self._mjd0)
        self.init_qpos = self._mjd0.qpos.copy()

        self.randomized_fields = tuple(randomized_fields)
        with self._scoped():
            self.model = mjw.put_model(
                mjm, batch_sizes=batch_sizes(self.randomized_fields, self.num_worlds, mjm)
            )
            self.model.opt.warn_overflow = _WARN_OVERFLOW
            if self.device.is_cuda:
                self.model.opt.graph_conditional = wp.is_conditional_graph_supported()
            self._model_views: dict[str, torch.Tensor] = {}  # per-world model fields
            self.data = mjw.put_data(
                mjm, self._mjd0, nworld=self.num_worlds, nconmax=self.nconmax, njmax=self.njmax
            )

        self.pipeline = ActuatorPipeline(
            pipeline_params(robot),
            self.backbone,
            self.num_worlds,
            self.physics_dt,
            device=self.device,
            decimation=self.decimation,
            lowpass_cutoff_hz=lowpass_cutoff_hz,
        )
        self._alloc_accumulators(impact_dv_max)
        self._make_views()
        self._field_defaults = {
            name: self._field_view(name)[0].clone() for name in self.field_names
        }

        # CUDA: capture and replay on a torch-created stream shared by warp (capture cannot run on
        # the legacy default stream); step() orders it against the caller's stream on the device.
        self._torch_stream = torch.cuda.Stream(self.torch_device) if self.device.is_cuda else None
        self._wp_stream = wp.stream_from_torch(self._torch_stream) if self.device.is_cuda else None

        all_worlds = torch.arange(self.num_worlds, device=self.torch_device)
        self.graph = None
        self._const_graphs: dict[int, wp.Graph] = {}
        self._graph_launches: dict[int, Callable[[], None]] = {}  # id(graph) -> its launches
        self.external_graphs: list = []  # Warp's records of external_capture (see there)
        self.reset(all_worlds)
        if use_graph:
            self.capture()

    # -----------------------------------------------------------------------------------------
    # Construction helpers.

    @contextlib.contextmanager
    def _scoped(self):
        """Warp device (mjw reads the default device) and, on CUDA, the simulator's stream."""
        with wp.ScopedDevice(self.device):
            if self.recording:  # the capture's stream is ours already (external_capture);
                # no sync on entering: a capturing stream may not wait on an outside event
                with wp.ScopedStream(self._wp_stream, sync_enter=False):
                    yield
            elif self._stream_ready():
                cur = torch.cuda.current_stream(self.torch_device)
                self._torch_stream.wait_stream(cur)  # see the caller's writes
                with wp.ScopedStream(self._wp_stream):
                    yield
                cur.wait_stream(self._torch_stream)  # the caller sees ours
            else:
                yield

    def _stream_ready(self) -> bool:
        return getattr(self, "_wp_stream", None) is not None

    def _alloc_accumulators(self, impact_dv_max: float) -> None:
        n, dev = self.num_worlds, self.device
        m, robot = self.mj_model, self.robot
        role = np.zeros(m.ngeom, dtype=np.int32)
        collides = (m.geom_contype != 0) | (m.geom_conaffinity != 0)
        role[(m.geom_bodyid == 0) & collides] |= kernels.GROUND
        role[robot.foot_geom_ids("left")] |= kernels.LEFT_FOOT
        role[robot.foot_geom_ids("right")] |= kernels.RIGHT_FOOT
        role[robot.termination_geom_ids] |= kernels.TERMINATION
        self._geom_role = wp.array(role, dtype=int, device=dev)
        self._foot_body = wp.array(robot.foot_body_ids.astype(np.int32), dtype=int, device=dev)
        self._foot_site = wp.array(robot.foot_site_ids.astype(np.int32), dtype=int, device=dev)
        self._dv_max = wp.array([impact_dv_max], dtype=float, device=dev)

        self._foot_vz = wp.zeros((n, 2), dtype=float, device=dev)
        self._dvz_sq = wp.zeros((n, 2), dtype=float, device=dev)
        self._dvz_sq_clipped = wp.zeros((n, 2), dtype=float, device=dev)
        self._foot_contact = wp.zeros((n, 2), dtype=wp.bool, device=dev)
        self._foot_foot = wp.zeros(n, dtype=wp.bool, device=dev)
        self._term_contact = wp.zeros(n, dtype=wp.bool, device=dev)
        self._diverged = wp.zeros(n, dtype=wp.bool, device=dev)
        self._diverged_step = wp.full(n, -1, dtype=int, device=dev)
        self._step_count = wp.zeros(1, dtype=int, device=dev)

    def _make_views(self) -> None:
        t, d, p = wp.to_torch, self.data, self.pipeline
        ctrl = t(d.ctrl)
        show = self.robot.actuator_ids("show")
        if len(show) and not np.array_equal(show, np.arange(show[0], show[0] + len(show))):
            raise ValueError("show-function actuators must be contiguous for the show_targets view")
        self.show_actuator_slice = (
            slice(int(show[0]), int(show[-1]) + 1) if len(show) else slice(0, 0)
        )
        self.views = SimViews(
            qpos=t(d.qpos),
            qvel=t(d.qvel),
            ctrl=ctrl,
            show_targets=ctrl[:, self.show_actuator_slice],
            act=t(d.act),
            xpos=t(d.xpos),
            xquat=t(d.xquat),
            xmat=t(d.xmat),
            xipos=t(d.xipos),
            site_xpos=t(d.site_xpos),
            subtree_com=t(d.subtree_com),
            cvel=t(d.cvel),
            sensordata=t(d.sensordata),
            xfrc_applied=t(d.xfrc_applied),
            qfrc_applied=t(d.qfrc_applied),
            time=t(d.time),
            nacon=t(d.nacon),
            contact_worldid=t(d.contact.worldid),
            contact_geom=t(d.contact.geom),
            contact_dist=t(d.contact.dist),
            contact_pos=t(d.contact.pos),
            contact_frame=t(d.contact.frame),
            q_target=p.targets,
            q_target_prev=p.target_prev,
            filtered_target=p.filtered_target,
            temperature=p.temperature,
            diverged=t(self._diverged),
            diverged_step=t(self._diverged_step),
            step_count=t(self._step_count),
        )
        self.accum = StepAccumulators(
            foot_dvz_sq=t(self._dvz_sq),
            foot_dvz_sq_clipped=t(self._dvz_sq_clipped),
            foot_vz=t(self._foot_vz),
            foot_contact=t(self._foot_contact),
            foot_foot_contact=t(self._foot_foot),
            termination_contact=t(self._term_contact),
            torque=p.torque,
            torque_sq_mean=p.torque_sq_mean,
            temperature_rate=p.temperature_rate,
        )
        self._overflow = t(d.overflow)
        # made once, as every view: on CUDA wp.to_torch is torch.as_tensor(device=), which the
        # step's no-host-sync check (profiling.no_host_sync) cannot tell from a copy of host data
        self._qacc_warmstart = t(d.qacc_warmstart)

    # -----------------------------------------------------------------------------------------
    # The policy step: what the graph records.

    def _launch_contact_flags(self) -> None:
        d = self.data
        wp.launch(
            kernels.contact_flags,
            dim=d.naconmax,
            inputs=[
                d.nacon,
                d.contact.geom,
                d.contact.worldid,
                d.contact.dist,
                d.contact.includemargin,
                d.contact.type,
                self._geom_role,
            ],
            outputs=[self._foot_contact, self._foot_foot, self._term_contact],
        )

    def _launch_foot_velocity(self, first: bool, init: bool = False) -> None:
        d = self.data
        wp.launch(
            kernels.foot_velocity,
            dim=(self.num_worlds, 2),
            inputs=[
                first,
                init,
                self._foot_body,
                self._foot_site,
                self.model.body_rootid,
                d.cvel,
                d.subtree_com,
                d.site_xpos,
                self._dv_max,
            ],
            outputs=[self._foot_vz, self._dvz_sq, self._dvz_sq_clipped],
        )

    def _refresh_kinematics(self) -> None:
        """Positions, frames, subtree CoMs and body velocities of the current qpos/qvel."""
        mjw.kinematics(self.model, self.data)
        mjw.com_pos(self.model, self.data)
        mjw.com_vel(self.model, self.data)

    def _launch_policy_step(self) -> None:
        m, d = self.model, self.data
        self._foot_contact.zero_()
        self._foot_foot.zero_()
        self._term_contact.zero_()
        for k in range(self.decimation):
            self.pipeline.launch(k, d.qpos, d.qvel, d.ctrl)
            mjw.step(m, d)
            self._launch_contact_flags()
            if k >= 1:  # after substep 0, cvel is the state the previous step already read
                self._launch_foot_velocity(first=(k == 1))
        self._refresh_kinematics()
        self._launch_foot_velocity(first=(self.decimation == 1))
        wp.launch(
            kernels.check_health,
            dim=self.num_worlds,
            inputs=[m.nq, m.nv, self.qvel_limit, d.qpos, d.qvel, self._step_count],
            outputs=[self._diverged, self._diverged_step],
        )
        wp.launch(kernels.count_step, dim=1, inputs=[self._step_count])

    def capture(self) -> None:
        """Record the policy step as a graph (again, e.g. after arrays had to be replaced), and
        the constants updates a reset makes (with and without the inverse weights), so that no
        capture (a host sync) happens later inside a step."""
        self.graph = self.capture_graph(self._launch_policy_step)
        self._const_graphs = {}
        for inertia in (True, False):
            groups = self._const_groups(None, inertia)
            if groups != mjw.SetConstGroup.NONE:
                self._const_graph(groups)

    def capture_graph(self, launches) -> wp.Graph:
        """Record ``launches()`` (warp work on this simulator's arrays) as a replayable graph.

        Runs it once first so every module is loaded (capture must not compile), restoring the
        state afterwards. Python's gc is off during capture: a collection during capture has
        corrupted graphs (mjlab, mujoco_warp issues).
        """
        if self.device.is_cuda and not wp.is_mempool_enabled(self.device):
            # mjw.step allocates its solver scratch per call: inside a capture that needs the
            # stream-ordered allocator.
            raise RuntimeError(
                f"CUDA graph capture needs Warp's memory pool on {self.device}: "
                "wp.set_mempool_enabled(device, True), or Simulator(..., use_graph=False)"
            )
        snapshot = self.save_state()
        with self._scoped():
            launches()
        self.load_state(snapshot)
        gc_enabled = gc.isenabled()
        gc.disable()
        try:
            with self._scoped():
                with wp.ScopedCapture(device=self.device, stream=self._wp_stream) as capture:
                    launches()
        finally:
            if gc_enabled:
                gc.enable()
        self._graph_launches[id(capture.graph)] = launches
        return capture.graph

    def launch_graph(self, graph: wp.Graph) -> None:
        """Replay a graph from ``capture_graph``, ordered after the caller's torch work.

        Inside ``external_capture`` (a CUDA graph may not be launched into a stream that is
        being captured) its launches run instead, and the outer capture records them."""
        with self._scoped():
            if self.recording:
                self._graph_launches[id(graph)]()
            else:
                wp.capture_launch(graph, stream=self._wp_stream)

    @contextlib.contextmanager
    def external_capture(self, conditional: bool = True):
        """Let a CUDA graph capture that the caller began on this simulator's stream
        (``torch.cuda.graph(g, stream=sim.torch_stream)``) record the simulator's work too:
        Warp is told of the capture and the simulator's own graphs launch as plain kernels.

        conditional: the solver's early exit as a conditional node of the outer graph (Warp
        pauses and resumes the capture to insert it, which gives the capture a new id), or
        (False) a fixed ``opt.iterations`` loop, as MuJoCo-Warp runs without graphs."""
        if not self.device.is_cuda:
            raise RuntimeError("external_capture needs a CUDA device")
        opt = self.model.opt
        was = opt.graph_conditional
        opt.graph_conditional = was and conditional
        wp.capture_begin(stream=self._wp_stream, external=True)
        self.recording = True
        try:
            yield
        finally:
            self.recording = False
            opt.graph_conditional = was
            # the Graph keeps the kernel modules it launched alive: kept with the simulator
            self.external_graphs.append(wp.capture_end(stream=self._wp_stream))

    @property
    def torch_stream(self):
        """The CUDA stream the simulator launches on (None on the CPU)."""
        return self._torch_stream

    def advance(self, q_target: torch.Tensor | None = None) -> None:
        """The device work of ``step`` (what a recorded environment step records)."""
        if q_target is not None:
            self.set_targets(q_target)
        if self.graph is not None:
            self.launch_graph(self.graph)
        else:
            with self._scoped():
                self._launch_policy_step()

    def forward(self) -> None:
        """Full mjw.forward, all worlds: contacts, constraint forces, sensors of this state."""
        with self._scoped():
            mjw.forward(self.model, self.data)

    # -----------------------------------------------------------------------------------------
    # Reset.

    def reset(
        self,
        worlds=None,
        qpos: torch.Tensor | None = None,
        qvel: torch.Tensor | None = None,
        temperature: torch.Tensor | None = None,
        q_target: torch.Tensor | None = None,
    ) -> None:
        """Put the given worlds into a state; the other worlds' state is untouched.

        ``worlds``: indices (the values have one row per index) or a bool mask (one row per
        world; only the masked worlds take them, without a host sync). qpos (n, nq) defaults to
        the init keyframe, qvel to zero, temperature (n, 15) to each world's ambient, q_target
        (the held backbone targets and filter state) to the backbone joint positions of qpos;
        show-function targets become the show joints' positions. Applied forces, warm start and
        time are cleared, as are accumulators and divergence flags. Then kinematics and body
        velocities are recomputed for all worlds (for the untouched worlds this reproduces the
        same values: their state did not change).
        """
        sel = self.selection(worlds)
        n, v, dev = W.count(sel), self.views, self.torch_device
        if qpos is None:
            qpos = torch.as_tensor(self.init_qpos, dtype=torch.float32, device=dev).expand(n, -1)
        qpos = torch.as_tensor(qpos, dtype=torch.float32, device=dev).reshape(n, -1)
        backbone_q = qpos[:, self._device_ids(self.backbone.qpos_adr)]
        if q_target is None:
            q_target = backbone_q
        with torch.no_grad():
            W.assign(v.qpos, sel, qpos)
            W.assign(
                v.qvel,
                sel,
                0.0 if qvel is None else torch.as_tensor(qvel, dtype=torch.float32, device=dev),
            )
            W.assign(v.act, sel, 0.0)
            W.assign(v.ctrl, sel, 0.0)
            show_q = qpos[:, self._device_ids(self.robot.qpos_ids("show"))]
            W.assign(v.show_targets, sel, show_q)
            for x in (
                v.xfrc_applied,
                v.qfrc_applied,
                v.time,
                self._qacc_warmstart,
            ):
                W.assign(x, sel, 0.0)
            self.pipeline.reset(sel, q_target, temperature)
            a = self.accum
            for x in (a.foot_dvz_sq, a.foot_dvz_sq_clipped, a.foot_contact):
                W.assign(x, sel, 0)
            W.assign(a.foot_foot_contact, sel, False)
            W.assign(a.termination_contact, sel, False)
            W.assign(v.diverged, sel, False)
            W.assign(v.diverged_step, sel, -1)
        with self._scoped():
            self._refresh_kinematics()
            self._launch_foot_velocity(first=True, init=True)

    # -----------------------------------------------------------------------------------------
    # Per-world model fields (absolute values; defaults kept).

    def _field_view(self, name: str) -> torch.Tensor:
        if name in PARAM_NAMES:
            return self.pipeline.params[name]
        if name not in self.randomized_fields:
            raise self._unknown_field(name)
        view = self._model_views.get(name)
        if view is None:  # one zero-copy view per field (the arrays are never replaced)
            view = self._model_views[name] = wp.to_torch(getattr(self.model, name))
        return view

    def set_field(
        self, name: str, worlds, values, element_ids=None, update_constants: bool = True
    ) -> None:
        """Write absolute ``values`` into field ``name`` for the given worlds (and elements).

        ``worlds``: indices, a bool mask (values for every world, the mask picks) or None (all).
        values broadcast (numpy rules, trailing dimensions first) to (n_worlds, n_elements, ...):
        one value per world is (n_worlds, 1). Mass, centre of mass, inertia and
        armature changes recompute MuJoCo's derived constants (mjw.set_const, all worlds; a few
        hundred small launches): randomize several fields with update_constants=False and call
        ``update_constants`` once. Actuator fields (kp, kd, tau_max, ...) take effect next substep.
        """
        view = self._field_view(name)
        sel = self.selection(worlds)
        values = torch.as_tensor(values, dtype=view.dtype, device=self.torch_device)
        el = None if element_ids is None else self._device_ids(element_ids)
        with torch.no_grad():
            W.assign(view, sel, values, cols=el)
        if update_constants and name in self.randomized_fields:
            self.update_constants((name,))

    def update_constants(self, fields=None, inertia: bool | None = None) -> None:
        """Recompute derived model constants after inertial fields changed (mjw.set_const).

        Subtree masses (FIXED group, one launch) always; the inverse weights at qpos0 that scale
        constraint softness (INERT0, a few hundred launches for all worlds) if ``inertia``
        (None: the simulator's ``inertia_constants``).
        """
        groups = self._const_groups(fields, inertia)
        if groups == mjw.SetConstGroup.NONE:
            return
        if self.graph is None:
            with self._scoped():
                self._const_launches(groups)()
            return
        self.launch_graph(self._const_graph(groups))

    def _const_graph(self, groups) -> wp.Graph:
        """set_const for these groups, recorded once and replayed (one launch instead of
        hundreds; it reads the model fields in place, so new values need no recapture)."""
        if groups not in self._const_graphs:
            self._const_graphs[groups] = self.capture_graph(self._const_launches(groups))
        return self._const_graphs[groups]

    def _const_groups(self, fields, inertia: bool | None):
        groups = set_const_groups(self.randomized_fields if fields is None else fields)
        if not (self.inertia_constants if inertia is None else inertia):
            groups &= ~mjw.SetConstGroup.INERT0
        return groups

    def _const_launches(self, groups):
        def launches():
            mjw.set_const(self.model, self.data, groups=groups, restore=True)
            self._refresh_kinematics()

        return launches

    # -----------------------------------------------------------------------------------------
    # Forces, parameters, health.

    @property
    def impact_dv_max(self) -> float:
        """Saturation of the per-substep foot velocity change (m/s; a host read)."""
        return float(wp.to_torch(self._dv_max).item())

    def set_impact_dv_max(self, dv_max: float) -> None:
        """Saturation of the per-substep foot velocity change in foot_dvz_sq_clipped (m/s)."""
        wp.to_torch(self._dv_max).fill_(float(dv_max))

    def check(self, raise_on_overflow: bool = True) -> torch.Tensor:
        """Check buffers and health (one host sync: call every N steps, not inside a step).

        Raises SimulationOverflowError naming the setting to raise when a contact or constraint
        buffer overflowed in any world since construction. Returns the (nworld,) bool mask of
        diverged worlds (non-finite state or |qvel| > qvel_limit; ``views.diverged_step`` says
        when), for the environment to reset; the mask is also available without a sync as
        ``views.diverged``.
        """
        overflow = self._overflow.cpu().numpy()
        if raise_on_overflow:
            for bit, setting in _BUFFER_OVERFLOWS.items():
                worlds = np.flatnonzero(overflow & int(bit))
                if len(worlds):
                    raise SimulationOverflowError(
                        f"MuJoCo-Warp {bit.name} overflow in {len(worlds)} world(s) "
                        f"(first {worlds[:8].tolist()}) "
                        f"with nconmax={self.nconmax}, njmax={self.njmax}: raise {setting}."
                    )
        return self.views.diverged.clone()

    # -----------------------------------------------------------------------------------------
    # State snapshots (graph warm-up, check_graph, evaluation).

    def _state_views(self) -> list[torch.Tensor]:
        v, p, a = self.views, self.pipeline, self.accum
        t = wp.to_torch
        return [
            v.qpos, v.qvel, v.act, v.ctrl, v.time, v.xfrc_applied, v.qfrc_applied,
            self._qacc_warmstart, self._overflow,
            p.target_prev, p.targets, p.filtered_target, p.temperature,
            t(p.temperature_start), p.torque, p.torque_sq_mean, p.temperature_rate,
            a.foot_dvz_sq, a.foot_dvz_sq_clipped, a.foot_vz, a.foot_contact, a.foot_foot_contact,
            a.termination_contact, v.diverged, v.diverged_step, v.step_count,
        ]  # fmt: skip

    def save_state(self) -> list[torch.Tensor]:
        """Copy of everything a step reads and writes (physics, pipeline, accumulators, flags).

        Model fields are not included. ``load_state`` puts it back; stepping on from there
        reproduces the same trajectory.
        """
        self.sync()
        return [x.clone() for x in self._state_views()]

    def load_state(self, snapshot: list[torch.Tensor]) -> None:
        with torch.no_grad():
            for dst, src in zip(self._state_views(), snapshot, strict=True):
                dst.copy_(src)
        with self._scoped():
            self._refresh_kinematics()
        self.sync()

    def sync(self) -> None:
        wp.synchronize_device(self.device)
        if self.device.is_cuda:
            torch.cuda.synchronize(self.torch_device)

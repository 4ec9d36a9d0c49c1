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

import copy

import mujoco
import mujoco_warp as mjw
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
from olaf.sim.accumulators import AccumulatorArrays
from olaf.sim.base import SimulatorBase, set_solver_limits
from olaf.sim.buffers import (
    WARN_OVERFLOW,
    default_nconmax,
    default_njmax,
    raise_on_buffer_overflow,
)
from olaf.sim.fields import DEFAULT_RANDOMIZED, batch_sizes, set_const_groups
from olaf.sim.graphs import GraphRunner
from olaf.sim.views import show_actuator_slice, warp_views


def default_device() -> str:
    """'cuda:0' when Warp sees a GPU, else Warp's CPU device."""
    return "cuda:0" if wp.is_cuda_available() else "cpu"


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
        self._init_common(robot, num_worlds, decimation, qvel_limit, check_every, randomized_fields)
        self.device = wp.get_device(device or default_device())
        self.torch_device = torch.device(
            "cpu" if self.device.is_cpu else f"cuda:{self.device.ordinal}"
        )
        self.inertia_constants = bool(inertia_constants)
        self.nconmax = int(nconmax if nconmax is not None else default_nconmax(robot))
        self.njmax = int(njmax if njmax is not None else default_njmax(robot.model, self.nconmax))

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

        with wp.ScopedDevice(self.device):  # mjw reads the default device; no stream yet
            self.model = mjw.put_model(
                mjm, batch_sizes=batch_sizes(self.randomized_fields, self.num_worlds, mjm)
            )
            self.model.opt.warn_overflow = WARN_OVERFLOW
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
        self.accum_arrays = AccumulatorArrays(
            mjm, robot, self.num_worlds, self.device, impact_dv_max
        )
        self._make_views()
        self._field_defaults = {
            name: self._field_view(name)[0].clone() for name in self.field_names
        }

        self.runner = GraphRunner(self.device, self.torch_device)
        all_worlds = torch.arange(self.num_worlds, device=self.torch_device)
        self.graph: wp.Graph | None = None
        self._const_graphs: dict[int, wp.Graph] = {}
        self.reset(all_worlds)
        if use_graph:
            self.capture()

    # -----------------------------------------------------------------------------------------
    # Construction helpers.

    def scoped(self):
        """Warp device (mjw reads the default device) and, on CUDA, the simulator's stream."""
        return self.runner.scoped()

    def _make_views(self) -> None:
        t, d, h = wp.to_torch, self.data, self.accum_arrays
        self.show_actuator_slice = show_actuator_slice(self.robot)
        self.views = warp_views(d, self.pipeline, h, self.show_actuator_slice)
        self.accum = h.step_accumulators(self.pipeline)
        self._overflow = t(d.overflow)
        # made once, as every view: on CUDA wp.to_torch is torch.as_tensor(device=), which the
        # step's no-host-sync check (profiling.no_host_sync) cannot tell from a copy of host data
        self._qacc_warmstart = t(d.qacc_warmstart)

    # -----------------------------------------------------------------------------------------
    # The policy step: what the graph records.

    def _refresh_kinematics(self) -> None:
        """Positions, frames, subtree CoMs and body velocities of the current qpos/qvel."""
        mjw.kinematics(self.model, self.data)
        mjw.com_pos(self.model, self.data)
        mjw.com_vel(self.model, self.data)

    def _launch_policy_step(self) -> None:
        m, d, h = self.model, self.data, self.accum_arrays
        h.clear_contacts()
        for k in range(self.decimation):
            self.pipeline.launch(k, d.qpos, d.qvel, d.ctrl)
            mjw.step(m, d)
            h.launch_contact_flags(d)
            if k >= 1:  # after substep 0, cvel is the state the previous step already read
                h.launch_foot_velocity(m, d, first=(k == 1))
        self._refresh_kinematics()
        h.launch_foot_velocity(m, d, first=(self.decimation == 1))
        h.launch_health(m, d, self.qvel_limit)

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
        return self.runner.capture(launches, self.save_state, self.load_state)

    def launch_graph(self, graph: wp.Graph) -> None:
        """Replay a graph from ``capture_graph``, ordered after the caller's torch work.

        Inside ``external_capture`` (a CUDA graph may not be launched into a stream that is
        being captured) its launches run instead, and the outer capture records them."""
        self.runner.launch(graph)

    def external_capture(self, conditional: bool = True):
        """Let a CUDA graph capture that the caller began on this simulator's stream
        (``torch.cuda.graph(g, stream=sim.torch_stream)``) record the simulator's work too:
        Warp is told of the capture and the simulator's own graphs launch as plain kernels.

        conditional: the solver's early exit as a conditional node of the outer graph (Warp
        pauses and resumes the capture to insert it, which gives the capture a new id), or
        (False) a fixed ``opt.iterations`` loop, as MuJoCo-Warp runs without graphs."""
        return self.runner.external_capture(self.model.opt, conditional)

    @property
    def recording(self) -> bool:
        """Inside a larger capture (external_capture): graphs launch as their kernels, no replay."""
        return self.runner.recording

    @recording.setter
    def recording(self, value: bool) -> None:
        self.runner.recording = value

    @property
    def external_graphs(self) -> list:
        """Warp's records of external_capture, kept alive with the simulator."""
        return self.runner.external_graphs

    @property
    def torch_stream(self):
        """The CUDA stream the simulator launches on (None on the CPU)."""
        return self.runner.torch_stream

    def advance(self, q_target: torch.Tensor | None = None) -> None:
        """The device work of ``step`` (what a recorded environment step records)."""
        if q_target is not None:
            self.set_targets(q_target)
        if self.graph is not None:
            self.launch_graph(self.graph)
        else:
            with self.scoped():
                self._launch_policy_step()

    def forward(self) -> None:
        """Full mjw.forward, all worlds: contacts, constraint forces, sensors of this state."""
        with self.scoped():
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
        with self.scoped():
            self._refresh_kinematics()
            self.accum_arrays.launch_foot_velocity(self.model, self.data, first=True, init=True)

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
        self._assign_field(name, self.selection(worlds), values, element_ids)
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
            with self.scoped():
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
        return float(wp.to_torch(self.accum_arrays.dv_max).item())

    def set_impact_dv_max(self, dv_max: float) -> None:
        """Saturation of the per-substep foot velocity change in foot_dvz_sq_clipped (m/s)."""
        wp.to_torch(self.accum_arrays.dv_max).fill_(float(dv_max))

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
            raise_on_buffer_overflow(overflow, self.nconmax, self.njmax)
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
        with self.scoped():
            self._refresh_kinematics()
        self.sync()

    def sync(self) -> None:
        wp.synchronize_device(self.device)
        if self.device.is_cuda:
            torch.cuda.synchronize(self.torch_device)

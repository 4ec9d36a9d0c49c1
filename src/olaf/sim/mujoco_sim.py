"""C MuJoCo behind the simulator interface (``sim.backend=mujoco``): many worlds on CPU threads.

One ``step`` is one ``mujoco.rollout`` call of ``decimation`` substeps for every world on a
persistent thread pool, with the actuator pipeline expressed as MuJoCo actuator dynamics
(``olaf.sim.native``: hold as the controls, low-pass and PD as the actuators, the torque-speed
derating checked after the call and re-run exactly where it binds, the thermal model integrated
from the recorded torques). Per-world model fields are per-world ``MjModel`` copies. The recorded
sensors give what the Warp backend's accumulators gather per substep; one kinematics pass per
world after the call gives the positions and body velocities the environment reads.

State is kept in float64 (MuJoCo's); ``views`` and ``accum`` are float32 torch tensors on the CPU
refreshed after every step and reset. Write only the inputs: ``set_targets`` (``q_target``),
``show_targets``, ``temperature`` and external wrenches; everything else is read back from the
physics state at the next refresh.
"""

from __future__ import annotations

import copy
import os

import mujoco
import numpy as np
import torch
import warp as wp
from mujoco import rollout

from olaf import worlds as W
from olaf.actuators import DECIMATION, LOWPASS_CUTOFF_HZ, PARAM_NAMES, pipeline_params
from olaf.sim import native
from olaf.sim.base import SimulatorBase, set_solver_limits
from olaf.sim.buffers import raise_on_arena_overflow
from olaf.sim.fields import DEFAULT_RANDOMIZED, INERTIAL_FIELDS, check_randomizable
from olaf.sim.native_state import (
    CONTROL,
    STATE,
    sole_vz,
    state_columns,
    unhealthy,
    write_kinematics,
)
from olaf.sim.views import native_accumulators, native_views, show_actuator_slice


def available_threads() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class MujocoSimulator(SimulatorBase):
    """``num_worlds`` Olaf worlds in C MuJoCo on ``threads`` CPU threads, with the Warp backend's
    semantics.

    Args as ``olaf.sim.Simulator``'s where they share a name; ``threads``: the rollout pool's
    size (None: every core this process may use). The Warp backend's buffer sizes, graphs and
    inertia schedule have no counterpart: C MuJoCo sizes its buffers from the model's memory,
    and changed inertial fields are recomputed exactly at ``update_constants``.
    """

    backend = "mujoco"

    def __init__(
        self,
        robot,
        num_worlds: int,
        threads: int | None = None,
        decimation: int = DECIMATION,
        lowpass_cutoff_hz: float | None = LOWPASS_CUTOFF_HZ,
        randomized_fields: tuple[str, ...] = DEFAULT_RANDOMIZED,
        impact_dv_max: float = 1.0,
        qvel_limit: float = 1.0e3,
        check_every: int = 50,
        init_key: str = "stand",
        solver_iterations: int | None = None,
        solver_ls_iterations: int | None = None,
    ):
        if int(num_worlds) < 1:
            raise ValueError(f"num_worlds={num_worlds}: expected at least 1")
        self._init_common(robot, num_worlds, decimation, qvel_limit, check_every, randomized_fields)
        n = self.num_worlds
        self.device = wp.get_device("cpu")
        self.torch_device = torch.device("cpu")
        self.threads = available_threads() if threads is None else int(threads)
        if self.threads < 1:
            raise ValueError(f"threads={threads}: expected at least 1")
        self.derated_reruns = 0  # worlds run again substep by substep (derating bound)
        self.graph = None  # the interface's "no recorded step"
        check_randomizable(self.randomized_fields)

        params = pipeline_params(robot)
        m, self.layout = native.native_model(robot, lowpass_cutoff_hz, params)
        set_solver_limits(m, solver_iterations, solver_ls_iterations)
        self.mj_model = m
        self._models = [copy.deepcopy(m) for _ in range(n)]
        self._datas = [mujoco.MjData(m) for _ in range(self.threads)]
        self._kin = mujoco.MjData(m)  # kinematics after each step, world by world
        self._pool = rollout.Rollout(nthread=self.threads if self.threads > 1 else 0)

        d0 = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d0, m.key(init_key).id)
        self.init_qpos = d0.qpos.copy()
        self._nstate = mujoco.mj_stateSize(m, STATE)
        self._ncontrol = mujoco.mj_stateSize(m, CONTROL)
        self._qpos_cols, self._qvel_cols, self._act_cols = state_columns(m)

        bb = self.layout.backbone_actuators
        self._bb_ctrl = bb
        self._bb_qpos = robot.qpos_ids("backbone")
        self._bb_dof = robot.dof_ids("backbone")
        self._show_qpos = robot.qpos_ids("show")
        self.show_actuator_slice = show_actuator_slice(robot)
        self._foot_body = robot.foot_body_ids.astype(np.int64)
        self._foot_site = robot.foot_site_ids.astype(np.int64)
        self._foot_root = m.body_rootid[self._foot_body].astype(np.int64)
        self.impact_dv_max = float(impact_dv_max)

        self._state = np.zeros((n, self._nstate))
        self._control = np.zeros((n, self.decimation, self._ncontrol))
        self._out_state = np.zeros((n, self.decimation, self._nstate))
        self._out_sensor = np.zeros((n, self.decimation, m.nsensordata))
        self._alloc_pipeline(params)
        self._alloc_views()
        self._alloc_fields()
        self.reset(None)

    # -----------------------------------------------------------------------------------------
    # Construction helpers.

    def _alloc_pipeline(self, params: dict[str, np.ndarray]) -> None:
        n, na = self.num_worlds, len(self._bb_ctrl)
        dec = self.decimation

        def warp2(values=None):
            if values is None:
                return wp.zeros((n, na), dtype=float, device="cpu")
            return wp.array(np.tile(np.asarray(values, np.float32), (n, 1)), dtype=float)

        self._param = {k: warp2(params[k]) for k in PARAM_NAMES}
        self.params = {k: wp.to_torch(v) for k, v in self._param.items()}
        self._temperature = warp2()
        self._torque = warp2()
        self._torque_sq_mean = warp2()
        self._temperature_rate = warp2()
        self._rec_torque = wp.zeros((n, dec, na), dtype=float, device="cpu")
        self._rec_qd = wp.zeros((n, dec, na), dtype=float, device="cpu")
        self._first_violation = wp.zeros(n, dtype=int, device="cpu")

    def _alloc_views(self) -> None:
        t, n = wp.to_torch, self.num_worlds
        filt, show = self.layout.backbone_act, self.show_actuator_slice
        self.views = native_views(
            self.mj_model, n, show, filt, len(self._bb_ctrl), t(self._temperature)
        )
        self.accum = native_accumulators(
            n, t(self._torque), t(self._torque_sq_mean), t(self._temperature_rate)
        )

    def _alloc_fields(self) -> None:
        """Per-world copies of the randomized MuJoCo fields (torch, the values set_field wrote;
        pushed into each world's MjModel). dof_damping is the joints' own: the model adds the
        show servos' kv on top (``native``)."""
        m, robot = self.mj_model, self.robot
        self._damping_offset = np.zeros(m.nv)
        self._damping_offset[self.layout.show_dofs] = self.layout.show_kv
        self._fields: dict[str, torch.Tensor] = {}
        self._field_defaults = {}
        for name in self.randomized_fields:
            value = np.array(getattr(robot.model, name), dtype=np.float64)
            self._field_defaults[name] = torch.tensor(value, dtype=torch.float32)
            self._fields[name] = self._field_defaults[name].expand(self.num_worlds, *value.shape)
            self._fields[name] = self._fields[name].clone()
        for name in PARAM_NAMES:
            self._field_defaults[name] = self.params[name][0].clone()
        self._const_dirty = np.zeros(self.num_worlds, dtype=bool)

    # -----------------------------------------------------------------------------------------
    # The policy step.

    def advance(self, q_target: torch.Tensor | None = None) -> None:
        """One policy step for every world: the substeps in one threaded C call."""
        if q_target is not None:
            self.set_targets(q_target)
        v, dec, lay = self.views, self.decimation, self.layout
        prev = v.q_target_prev.numpy().astype(np.float64)
        new = v.q_target.numpy().astype(np.float64)
        c = self._control
        nu, nv = self.mj_model.nu, self.mj_model.nv
        c[:, :, self._bb_ctrl] = native.hold_controls(prev, new, dec)
        c[:, :, self.show_actuator_slice] = v.show_targets.numpy()[:, None, :]
        c[:, :, nu : nu + nv] = v.qfrc_applied.numpy()[:, None, :]
        c[:, :, nu + nv :] = v.xfrc_applied.numpy().reshape(self.num_worlds, 1, -1)
        t_expected = self._state[:, 0] + dec * self.physics_dt

        self._rollout(self._models, self._state, c, self._out_state, self._out_sensor)
        self._record(slice(None))
        self._first_violation.fill_(dec)
        wp.launch(
            native.derating_violations,
            dim=(self.num_worlds, len(self._bb_ctrl)),
            inputs=[
                self._rec_torque,
                self._rec_qd,
                self._param["tau_max"],
                self._param["vel_derate"],
                self._param["vel_max"],
            ],
            outputs=[self._first_violation],
            device="cpu",
        )
        first = self._first_violation.numpy()
        derated = np.flatnonzero(first < dec)
        if len(derated):
            self.derated_reruns += len(derated)
            self._exact_substeps(derated, first[derated])
        native.launch_thermal(
            self.physics_dt,
            self._rec_torque,
            self._param,
            self._temperature,
            self._torque,
            self._torque_sq_mean,
            self._temperature_rate,
        )
        v.q_target_prev.copy_(v.q_target)
        self._state[:] = self._out_state[:, -1]

        sensor = self._out_sensor
        a = self.accum
        foot, feet, body = native.substep_contacts(sensor, lay)
        a.foot_contact.copy_(torch.from_numpy(foot))
        a.foot_foot_contact.copy_(torch.from_numpy(feet))
        a.termination_contact.copy_(torch.from_numpy(body))
        self._refresh(slice(None))
        dv2, clipped = native.foot_dv_sums(sensor, lay, a.foot_vz.numpy(), self.impact_dv_max)
        a.foot_dvz_sq.copy_(torch.from_numpy(dv2))
        a.foot_dvz_sq_clipped.copy_(torch.from_numpy(clipped))
        v.ctrl[:, self._bb_ctrl] = a.torque

        bad = unhealthy(self._state, self._qvel_cols, self.qvel_limit, t_expected, self.physics_dt)
        new_bad = torch.from_numpy(bad) & ~v.diverged
        v.diverged_step[new_bad] = int(v.step_count[0])
        v.diverged |= new_bad
        v.step_count += 1

    def _rollout(self, models, state, control, out_state, out_sensor) -> None:
        self._pool.rollout(
            models,
            self._datas,
            state,
            control,
            control_spec=int(CONTROL),
            state=out_state,
            sensordata=out_sensor,
            nstep=control.shape[1],
            skip_checks=True,
        )

    def _record(self, rows) -> None:
        """Copy the recorded backbone torques and joint speeds into the pipeline's arrays."""
        lay = self.layout
        self._rec_torque.numpy()[rows] = self._out_sensor[rows][:, :, lay.torque]
        self._rec_qd.numpy()[rows] = self._out_sensor[rows][:, :, lay.joint_vel]

    def _exact_substeps(self, worlds: np.ndarray, start: np.ndarray) -> None:
        """Run these worlds' substeps again one at a time from ``start`` (each world's first
        substep out of the derated band; those before it stand), each with forcerange set to
        the derated band at its starting joint speeds: the pipeline's clip, exactly."""
        dec = self.decimation
        k_worlds = len(worlds)
        state = np.zeros((k_worlds, self._nstate))
        control = self._control[worlds]
        qd = wp.zeros((k_worlds, len(self._bb_ctrl)), dtype=float, device="cpu")
        lower = wp.zeros_like(qd)
        upper = wp.zeros_like(qd)
        names = ("tau_max", "vel_derate", "vel_max")
        rows = {k: wp.array(self.params[k].numpy()[worlds]) for k in names}
        for k in range(int(start.min()), dec):
            joining = np.flatnonzero(start == k)  # the state before substep k stands for these
            for j in joining:
                world = worlds[j]
                state[j] = self._state[world] if k == 0 else self._out_state[world, k - 1]
            active = np.flatnonzero(start <= k)
            qd.numpy()[:] = state[:, self._qvel_cols][:, self._bb_dof]
            native.launch_derated_band(qd, rows, lower, upper)
            lo, hi = lower.numpy(), upper.numpy()
            models = [self._models[worlds[j]] for j in active]
            for j, model in zip(active, models, strict=True):
                native.write_forcerange(model, self.layout, lo[j], hi[j])
            out_state = np.zeros((len(active), 1, self._nstate))
            out_sensor = np.zeros((len(active), 1, self.mj_model.nsensordata))
            sub_control = np.ascontiguousarray(control[active, k : k + 1])
            self._rollout(models, state[active], sub_control, out_state, out_sensor)
            self._out_state[worlds[active], k] = out_state[:, 0]
            self._out_sensor[worlds[active], k] = out_sensor[:, 0]
            state[active] = out_state[:, 0]
        tau = self.params["tau_max"].numpy()[worlds]
        for i, world in enumerate(worlds):
            native.write_forcerange(self._models[world], self.layout, -tau[i], tau[i])
        self._record(worlds)

    def _refresh(self, rows) -> None:
        """Views of these worlds' state: qpos, qvel, act, time, and kinematics (positions, frames,
        subtree CoMs, body velocities), world by world; the sole speeds from cvel."""
        v, s = self.views, self._state
        worlds = np.arange(self.num_worlds)[rows]
        v.qpos.numpy()[worlds] = s[worlds][:, self._qpos_cols]
        v.qvel.numpy()[worlds] = s[worlds][:, self._qvel_cols]
        v.act.numpy()[worlds] = s[worlds][:, self._act_cols]
        v.time.numpy()[worlds] = s[worlds, 0]
        qpos, qvel = s[:, self._qpos_cols], s[:, self._qvel_cols]
        write_kinematics(self._models, self._kin, qpos, qvel, worlds, v)
        idx = torch.as_tensor(worlds)
        self.accum.foot_vz[idx] = sole_vz(v, idx, self._foot_body, self._foot_site, self._foot_root)

    # -----------------------------------------------------------------------------------------
    # Reset.

    def _host_rows(self, worlds) -> tuple[np.ndarray, torch.Tensor]:
        """The selection as host indices, and the selection itself (for values given per world
        with a mask: their rows are picked by the mask)."""
        sel = self.selection(worlds)
        ids = sel.nonzero().squeeze(-1) if W.is_mask(sel) else sel
        return ids.numpy(), sel

    @staticmethod
    def _rows_of(values: torch.Tensor, sel: torch.Tensor) -> torch.Tensor:
        return values[sel] if W.is_mask(sel) and values.shape[0] == sel.shape[0] else values

    def reset(
        self,
        worlds=None,
        qpos: torch.Tensor | None = None,
        qvel: torch.Tensor | None = None,
        temperature: torch.Tensor | None = None,
        q_target: torch.Tensor | None = None,
    ) -> None:
        """As ``olaf.sim.Simulator.reset``: these worlds start in qpos (default: the init keyframe)
        with qvel (zero), temperature (ambient) and held targets q_target (the backbone's
        positions); forces, time and accumulators cleared."""
        ids, sel = self._host_rows(worlds)
        if len(ids) == 0:
            return
        k = len(ids)
        if qpos is None:
            qpos = torch.as_tensor(self.init_qpos, dtype=torch.float64).expand(k, -1)
        else:
            qpos = self._rows_of(torch.as_tensor(qpos), sel).reshape(k, -1).double()
        qvel = (
            torch.zeros(k, self.mj_model.nv, dtype=torch.float64)
            if qvel is None
            else self._rows_of(torch.as_tensor(qvel), sel).double().expand(k, -1)
        )
        if q_target is None:
            q_target = qpos[:, self._bb_qpos]
        else:
            q_target = self._rows_of(torch.as_tensor(q_target), sel).double().expand(k, -1)
        s = self._state
        s[ids] = 0.0
        s[ids, self._qpos_cols] = qpos.numpy()
        s[ids, self._qvel_cols] = qvel.numpy()
        act = np.zeros((k, self.mj_model.na))
        if len(self.layout.backbone_act):
            act[:, self.layout.backbone_act] = q_target.numpy()
        s[ids, self._act_cols] = act
        v, a = self.views, self.accum
        t = torch.as_tensor(ids)
        qt = q_target.float()
        v.q_target[t] = qt
        v.q_target_prev[t] = qt
        v.ctrl[t] = 0.0
        v.show_targets[t] = qpos[:, self._show_qpos].float()
        v.xfrc_applied[t] = 0.0
        v.qfrc_applied[t] = 0.0
        if temperature is None:
            v.temperature[t] = self.params["thermal_T_ambient"][t]
        else:
            v.temperature[t] = self._rows_of(torch.as_tensor(temperature), sel).float()
        for x in (
            a.torque,
            a.torque_sq_mean,
            a.temperature_rate,
            a.foot_dvz_sq,
            a.foot_dvz_sq_clipped,
        ):
            x[t] = 0.0
        a.foot_contact[t] = False
        a.foot_foot_contact[t] = False
        a.termination_contact[t] = False
        v.diverged[t] = False
        v.diverged_step[t] = -1
        self._refresh(ids)

    def forward(self) -> None:
        """Kinematics and body velocities of the current state, all worlds."""
        self._refresh(slice(None))

    # -----------------------------------------------------------------------------------------
    # Per-world model fields.

    def _field_view(self, name: str) -> torch.Tensor:
        if name in PARAM_NAMES:
            return self.params[name]
        if name not in self._fields:
            raise self._unknown_field(name)
        return self._fields[name]

    def set_field(
        self, name: str, worlds, values, element_ids=None, update_constants: bool = True
    ) -> None:
        """As ``olaf.sim.Simulator.set_field``; the changed worlds' MjModels follow at once
        (inertial fields' derived constants at ``update_constants``)."""
        ids, sel = self._host_rows(worlds)
        view = self._assign_field(name, sel, values, element_ids)
        if name in ("kp", "kd", "tau_max"):
            kp, kd, tau = (self.params[k].numpy() for k in ("kp", "kd", "tau_max"))
            for w in ids:
                native.write_gains(self._models[w], self.layout, kp[w], kd[w], tau[w])
        elif name in self._fields:
            rows = view.numpy()
            for w in ids:
                value = rows[w] + self._damping_offset if name == "dof_damping" else rows[w]
                getattr(self._models[w], name)[...] = value
            if name in INERTIAL_FIELDS:
                self._const_dirty[ids] = True
                if update_constants:
                    self.update_constants((name,))

    def update_constants(self, fields=None, inertia: bool | None = None) -> None:
        """mj_setConst for the worlds whose inertial fields changed (exact: C MuJoCo recomputes
        one world's constants in microseconds, so no schedule is needed)."""
        for w in np.flatnonzero(self._const_dirty):
            mujoco.mj_setConst(self._models[w], self._kin)
        self._const_dirty[:] = False

    def set_impact_dv_max(self, dv_max: float) -> None:
        """Saturation of the per-substep foot velocity change in foot_dvz_sq_clipped (m/s)."""
        self.impact_dv_max = float(dv_max)

    # -----------------------------------------------------------------------------------------
    # Health and snapshots.

    def check(self, raise_on_overflow: bool = True) -> torch.Tensor:
        """Raise SimulationOverflowError if C MuJoCo ran out of its arena in any world (the
        model's ``<size memory>`` is too small); return the (nworld,) diverged mask."""
        if raise_on_overflow:
            raise_on_arena_overflow(self._datas, self.robot.xml_path.name)
        return self.views.diverged.clone()

    def _snapshot_tensors(self) -> list[torch.Tensor]:
        v, a = self.views, self.accum
        return [
            v.q_target, v.q_target_prev, v.ctrl, v.xfrc_applied, v.qfrc_applied, v.temperature,
            v.diverged, v.diverged_step, v.step_count, a.foot_dvz_sq, a.foot_dvz_sq_clipped,
            a.foot_vz, a.foot_contact, a.foot_foot_contact, a.termination_contact, a.torque,
            a.torque_sq_mean, a.temperature_rate,
        ]  # fmt: skip

    def save_state(self) -> list:
        """Copy of everything a step reads and writes; ``load_state`` puts it back."""
        return [self._state.copy(), *(x.clone() for x in self._snapshot_tensors())]

    def load_state(self, snapshot: list) -> None:
        self._state[:] = snapshot[0]
        with torch.no_grad():
            for dst, src in zip(self._snapshot_tensors(), snapshot[1:], strict=True):
                dst.copy_(src)
        foot_vz = self.accum.foot_vz.clone()
        self._refresh(slice(None))
        self.accum.foot_vz.copy_(foot_vz)

    def sync(self) -> None:
        """Nothing runs asynchronously here."""

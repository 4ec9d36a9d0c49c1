"""Show functions (paper, "Show Functions"): PD in actuator space, with the jaw's costume
feedforward, on a model whose show servos are torque motors.

The MJCF models the show functions in functional coordinates; the servos drive several of them
through linkages. The pieces, each in its own module:

- ``linkages``: the 4-bars and the arm's spherical 5-bar, Olaf's dimensions;
- ``mechanisms``: which servo drives which joint, exact actuator state and Jacobian;
- ``show_maps``: the fitted functional -> actuator maps and their errors;
- ``costume``: the costume's torque on the jaw and the feedforward;
- this module: the servo loops (``ShowController``) and the runtime's model;
- ``jaw_bench``: the show functions on a bench, the jaw feedforward measured and tested there;
- ``show_report``: ``python -m olaf.runtime.show_report`` prints linkages, fits and jaw study.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from olaf.runtime.costume import CostumeModel, JawFeedforward
from olaf.runtime.mechanisms import JAW, SHOW_JOINTS, ShowMechanisms
from olaf.runtime.show_maps import ShowMaps

# ---------------------------------------------------------------------------------------------
# PD in actuator space, running at the physics rate.


@dataclass
class ServoGains:
    kp: np.ndarray
    kd: np.ndarray
    tau_max: np.ndarray

    @classmethod
    def from_robot(cls, robot) -> ServoGains:
        p = robot.actuator_params(list(SHOW_JOINTS))
        return cls(kp=p["kp"].copy(), kd=p["kd"].copy(), tau_max=p["tau_max"].copy())


@dataclass
class ShowController:
    """Functional targets -> actuator targets (fitted maps) -> PD per servo in actuator space
    (+ jaw feedforward) -> joint torques tau_q = J^T tau_a written to the show motors' ctrl.

    Targets arrive at the policy rate and are linearly interpolated over the substeps (first-order
    hold, as the backbone's). The costume's torque on the jaw is applied here too (it is part of
    the simulated world, not of the controller), through ``qfrc_applied``.
    """

    model: mujoco.MjModel
    maps: ShowMaps
    gains: ServoGains
    feedforward: JawFeedforward | None = None
    costume: CostumeModel | None = None
    decimation: int = 12
    mechanisms: ShowMechanisms = field(default_factory=ShowMechanisms)

    def __post_init__(self):
        m = self.model
        self.qpos_adr = np.array([m.joint(n).qposadr[0] for n in SHOW_JOINTS])
        self.dof_adr = np.array([m.joint(n).dofadr[0] for n in SHOW_JOINTS])
        self.ctrl_adr = np.array([m.actuator(n).id for n in SHOW_JOINTS])
        for i in self.ctrl_adr:
            if (
                m.actuator_biastype[i] != mujoco.mjtBias.mjBIAS_NONE
                or m.actuator_gainprm[i, 0] != 1
            ):
                raise ValueError(
                    f"show actuator {m.actuator(i).name!r} must be a motor (ctrl = torque); "
                    "build the model from olaf.runtime.show.show_motor_spec"
                )
        self.jaw_dof = m.joint("jaw").dofadr[0]
        n = len(SHOW_JOINTS)
        self.target_prev = np.zeros(n)  # actuator space
        self.target_new = np.zeros(n)
        self._lo = np.array([self.maps.region[name][0] for name in SHOW_JOINTS])
        self._hi = np.array([self.maps.region[name][1] for name in SHOW_JOINTS])
        self._hold()
        self.functional_target = np.zeros(n)
        self.actuator_pos = np.zeros(n)
        self.actuator_torque = np.zeros(n)

    def reset(self, data: mujoco.MjData, functional_target: np.ndarray | None = None) -> None:
        q = data.qpos[self.qpos_adr]
        self.mechanisms.reset(q)
        f = q.copy() if functional_target is None else np.asarray(functional_target, dtype=float)
        self.functional_target = f.copy()
        self.target_prev = self.target_new = self.maps.to_actuator(f)
        self._hold()

    def set_targets(self, functional_target: np.ndarray, clip: bool = True) -> None:
        """New functional targets (10,) for the next policy step (clipped to the region the maps
        were fitted over, unless told otherwise)."""
        f = np.asarray(functional_target, dtype=float)
        self.functional_target = np.clip(f, self._lo, self._hi) if clip else f.copy()
        self.target_prev = self.target_new
        self.target_new = self.maps.to_actuator(self.functional_target)
        self._hold()

    def _hold(self) -> None:
        """The policy step's first-order hold, laid out for its substeps: the targets (dec, 10),
        their rate, and the jaw's feedforward at each substep's target (so ``decimation`` and
        ``feedforward`` take effect at the next ``set_targets`` or ``reset``)."""
        k = np.arange(1, self.decimation + 1)[:, None] / self.decimation
        step = self.target_new - self.target_prev
        self._targets = self.target_prev + k * step
        # The hold's slope is the target velocity: damping acts on the rate error, so a moving
        # target is not dragged behind by the D term.
        self._target_rate = step / (self.decimation * self.model.opt.timestep)
        ff = self.feedforward
        self._jaw_ff = None if ff is None else ff.torque(self._targets[:, JAW]).tolist()

    def substep(self, k: int, data: mujoco.MjData) -> None:
        """Torques of substep k (before mj_step)."""
        q, qd = data.qpos[self.qpos_adr], data.qvel[self.dof_adr]
        a, a_dot, J = self.mechanisms.state(q, qd)
        g = self.gains
        tau = g.kp * (self._targets[k] - a) + g.kd * (self._target_rate - a_dot)
        if self._jaw_ff is not None:
            tau[JAW] += self._jaw_ff[k]
        np.clip(tau, -g.tau_max, g.tau_max, out=tau)
        self.actuator_pos, self.actuator_torque = a, tau
        data.ctrl[self.ctrl_adr] = J.apply_transpose(tau)
        if self.costume is not None:
            data.qfrc_applied[self.jaw_dof] = self.costume.torque_at(float(q[JAW]))


# ---------------------------------------------------------------------------------------------
# The runtime's model: show servos as motors (the bench's is ``jaw_bench.bench_model``).


def set_show_motors(spec: mujoco.MjSpec, limit: float = 50.0) -> None:
    """Turn the MJCF's show-function position servos into torque motors (ctrl = joint torque);
    the servo loop then runs in actuator space in ShowController. The actuator-space torque
    limits are applied there; this joint-space range is only a guard."""
    for name in SHOW_JOINTS:
        a = spec.actuator(name)
        a.set_to_motor()
        a.ctrllimited = True
        a.ctrlrange = [-limit, limit]
        a.forcelimited = False


def show_motor_spec(robot) -> mujoco.MjSpec:
    """Olaf for the runtime: the same MJCF and parameters as training, show servos as motors."""
    spec = robot.spec()
    set_show_motors(spec)
    return spec

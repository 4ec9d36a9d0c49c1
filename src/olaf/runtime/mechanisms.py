"""The show functions' mechanisms together: which actuator drives each functional joint, and the
exact actuator state (what the servos' encoders read), its Jacobian d a / d q and forward
kinematics, every loop closed by ``olaf.runtime.linkages``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from olaf.robot import GROUPS
from olaf.runtime.linkages import ARM_LINKAGE, EYE_PITCH_LINKAGE, EYELID_LINKAGE, JAW_LINKAGE

# Functional joints (robot.groups["show"]) and the actuator driving each, in the same order.
SHOW_JOINTS = GROUPS["show"]
SHOW_ACTUATORS = (
    "left_arm_1",
    "left_arm_2",
    "right_arm_1",
    "right_arm_2",
    "jaw",
    "eyebrow",
    "left_eye_yaw",
    "right_eye_yaw",
    "eye_pitch",
    "eyelid",
)
ARM = {"left": (0, 1), "right": (2, 3)}  # (swing, pitch) indices in SHOW_JOINTS
JAW, EYEBROW, LEFT_EYE_YAW, RIGHT_EYE_YAW, EYE_PITCH, EYELID = range(4, 10)


# ---------------------------------------------------------------------------------------------
# The mechanisms together: exact actuator state (what the servos' encoders read) and Jacobian.


def _read_only(values) -> np.ndarray:
    a = np.array(values)
    a.flags.writeable = False
    return a


@dataclass
class MechanismJacobian:
    """J = d a / d q of the show functions: diagonal (each actuator's own joint) plus, per arm,
    d a2 / d swing (actuator 2 moves when the yoke swings). Stored sparse: it is applied twice
    per physics substep."""

    diag: np.ndarray  # (10,)
    arm_swing: np.ndarray  # (2,) d a2 / d swing, left and right

    rows = _read_only([ARM["left"][1], ARM["right"][1]])  # the a2 rows
    cols = _read_only([ARM["left"][0], ARM["right"][0]])  # the swing columns

    def apply(self, v: np.ndarray) -> np.ndarray:
        """J v (joint rates -> actuator rates)."""
        out = self.diag * v
        out[self.rows] += self.arm_swing * v[self.cols]
        return out

    def apply_transpose(self, tau: np.ndarray) -> np.ndarray:
        """J^T tau (actuator torques -> joint torques, by virtual work)."""
        out = self.diag * tau
        out[self.cols] += self.arm_swing * tau[self.rows]
        return out

    def dense(self) -> np.ndarray:
        J = np.diag(self.diag)
        J[self.rows, self.cols] = self.arm_swing
        return J


_ARM_JOINTS = tuple(ARM.values())
_EYE_LINKAGES = ((EYE_PITCH, EYE_PITCH_LINKAGE), (EYELID, EYELID_LINKAGE))


class ShowMechanisms:
    """Actuator angles, rates and d a / d q of the 10 show functions from the functional joint
    state, by closing each loop (Newton warm-started from the previous call: 600 Hz)."""

    def __init__(self):
        self._arm_a2 = np.zeros(2)
        self._eye = np.zeros(2)  # eye pitch, eyelid actuator angles

    def reset(self, q: np.ndarray) -> None:
        """Solve from scratch (no warm start) at joint state q (10,)."""
        q = np.asarray(q, dtype=float)
        for i, (s, p) in enumerate(ARM.values()):
            self._arm_a2[i] = ARM_LINKAGE.actuator(q[[s]], q[[p]])[1][0]
        self._eye[0] = EYE_PITCH_LINKAGE.actuator(q[[EYE_PITCH]])[0]
        self._eye[1] = EYELID_LINKAGE.actuator(q[[EYELID]])[0]

    def state(self, q: np.ndarray, qd: np.ndarray):
        """(a, a_dot, J): actuator angles (10,), rates (10,), J = d a / d q (MechanismJacobian)."""
        a = np.array(q, dtype=float)  # a copy: the identity joints' actuator angles are q's
        qs = a.tolist()
        diag = np.ones(len(SHOW_JOINTS))
        swing = np.zeros(2)
        for i, (si, pi) in enumerate(_ARM_JOINTS):
            a2, cs, cp, ca = ARM_LINKAGE.actuator_warm(qs[si], qs[pi], self._arm_a2[i])
            self._arm_a2[i] = a[pi] = a2
            swing[i], diag[pi] = -cs / ca, -cp / ca
        for k, (idx, link) in enumerate(_EYE_LINKAGES):
            th, dt, dp = link.actuator_warm(qs[idx], self._eye[k])
            self._eye[k] = a[idx] = th
            diag[idx] = -dp / dt
        J = MechanismJacobian(diag, swing)
        return a, J.apply(np.asarray(qd, dtype=float)), J


def forward_kinematics(a: np.ndarray) -> np.ndarray:
    """Functional pose (10,) that actuator angles a (10,) produce: every loop closed exactly."""
    a = np.asarray(a, dtype=float)
    f = a.copy()
    for swing, pitch in ARM.values():
        f[pitch] = ARM_LINKAGE.functional(a[[swing]], a[[pitch]])[1][0]
    f[EYE_PITCH] = EYE_PITCH_LINKAGE.functional(a[[EYE_PITCH]])[0]
    f[EYELID] = EYELID_LINKAGE.functional(a[[EYELID]])[0]
    return f


def upper_jaw_angle(q_jaw) -> np.ndarray:
    """The upper jaw's opening (rad, + = lifts) that the 4-bar couples to the lower jaw."""
    return -JAW_LINKAGE.functional(np.atleast_1d(q_jaw))

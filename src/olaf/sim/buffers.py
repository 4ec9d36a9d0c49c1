"""The contact and constraint buffers: their default sizes per world, and the error either backend
raises when one ran out (the results are wrong then, so an overflow never passes silently).

MuJoCo-Warp allocates fixed buffers (``nconmax``, ``njmax``) and flags an overflow per world;
C MuJoCo takes its buffers from the model's arena (``<size memory>``) and warns when it is full.
"""

from __future__ import annotations

import mujoco
import mujoco_warp as mjw
import numpy as np

from olaf.config import ConfigError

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
WARN_OVERFLOW = int(mjw.OverflowType.BROADPHASE | mjw.OverflowType.NARROWPHASE)

# C MuJoCo's own buffer warnings: the arena ran out (results are wrong, as an overflow in Warp).
_ARENA_WARNINGS = {
    mujoco.mjtWarning.mjWARN_CONTACTFULL: "contacts",
    mujoco.mjtWarning.mjWARN_CNSTRFULL: "constraint rows",
}


class SimulationOverflowError(ConfigError):
    """A contact or constraint buffer overflowed; the message names the setting to raise (a
    ``ConfigError``: the commands report it as one line, as any other setting out of range)."""


def default_nconmax(robot) -> int:
    """Contacts one world can make at most: each foot sphere with the floor and with the other
    foot's spheres, plus 2 per termination shell on the floor (a capsule lying flat). Contacts of
    all worlds share one buffer of nconmax x num_worlds, so this is also a generous average."""
    left, right = len(robot.foot_geom_ids("left")), len(robot.foot_geom_ids("right"))
    return left + right + left * right + 2 * len(robot.termination_geom_ids)


def default_njmax(model: mujoco.MjModel, nconmax: int) -> int:
    """Constraint rows: per contact 2 (condim - 1) for pyramidal cones (condim for elliptic), a
    friction-loss row per dof, and a limit row per joint."""
    condim = int(model.geom_condim.max())
    pyramidal = model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    per_contact = 2 * (condim - 1) if pyramidal and condim > 1 else condim
    return per_contact * nconmax + model.nv + model.njnt


def raise_on_buffer_overflow(overflow: np.ndarray, nconmax: int, njmax: int) -> None:
    """SimulationOverflowError naming the setting to raise if MuJoCo-Warp's per-world overflow
    bits (``overflow``, nworld) say a buffer was too small in any world."""
    for bit, setting in _BUFFER_OVERFLOWS.items():
        worlds = np.flatnonzero(overflow & int(bit))
        if len(worlds):
            raise SimulationOverflowError(
                f"MuJoCo-Warp {bit.name} overflow in {len(worlds)} world(s) "
                f"(first {worlds[:8].tolist()}) "
                f"with nconmax={nconmax}, njmax={njmax}: raise {setting}."
            )


def raise_on_arena_overflow(datas, xml_name: str) -> None:
    """SimulationOverflowError if C MuJoCo ran out of its arena in any of these MjData (the
    model's ``<size memory>`` in ``xml_name`` is too small)."""
    for warning, what in _ARENA_WARNINGS.items():
        if any(d.warning[warning].number for d in datas):
            raise SimulationOverflowError(
                f"C MuJoCo ran out of arena memory for {what}: raise <size memory> in {xml_name}"
            )

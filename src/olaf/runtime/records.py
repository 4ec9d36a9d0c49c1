"""What a runtime run records: the per-tick log (``TickLog``, filled by ``Runtime.run``) and its
arrays, one tick's output (``TickOutput``), the run's summary (``RunSummary``), and how far a
logged walk went against its command (``walked_distance``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from olaf.kinds import COMMAND_NAMES
from olaf.runtime.animation import EngineEvent
from olaf.runtime.mechanisms import JAW, upper_jaw_angle


@dataclass(frozen=True)
class PendingReference:
    """A tick's reference joint pose, computed when the log is read: the generator and its
    inputs (batch 1). A learned policy does not read the reference, so the loop leaves it to the
    log, which evaluates all of a run's at once (``resolve_references``)."""

    generator: Callable
    path_frame: torch.Tensor  # (1, 3)
    command: torch.Tensor  # (1, n)
    phase: torch.Tensor  # (1,)


def resolve_references(entries: list) -> np.ndarray:
    """(T, 15) the reference joint positions of a log's entries: arrays as they are, pending ones
    by one batched call per generator."""
    out: list = list(entries)
    pending: dict[int, list[int]] = {}
    for i, e in enumerate(entries):
        if isinstance(e, PendingReference):
            pending.setdefault(id(e.generator), []).append(i)
    with torch.inference_mode():
        for rows in pending.values():
            first = entries[rows[0]]
            x = first.generator(
                *(torch.cat([getattr(entries[i], k) for i in rows]) for k in _REFERENCE_INPUTS)
            )
            for i, q in zip(rows, x.joint_pos.double().numpy(), strict=True):
                out[i] = q
    return np.array(out)


_REFERENCE_INPUTS = ("path_frame", "command", "phase")


@dataclass
class TickLog:
    """Arrays over ticks (T, ...) and the event list, filled by Runtime.run."""

    time: list = field(default_factory=list)
    mode: list = field(default_factory=list)  # "stand" | "walk" of the active policy
    phase: list = field(default_factory=list)
    command: list = field(default_factory=list)  # g_t of the active policy
    pose: list = field(default_factory=list)  # the engine's pose over CHANNELS (before limits)
    show_targets: list = field(default_factory=list)  # functional (SHOW_JOINTS)
    show_actuator_targets: list = field(default_factory=list)
    show_q: list = field(default_factory=list)  # measured functional joint positions
    pd_targets: list = field(default_factory=list)  # backbone (15)
    # backbone reference joint positions (arrays or PendingReference: ``arrays`` resolves them)
    reference_q: list = field(default_factory=list)
    q: list = field(default_factory=list)  # backbone joint positions
    torso_pos: list = field(default_factory=list)
    torso_up: list = field(default_factory=list)  # z component of the torso's z axis
    path_frame: list = field(default_factory=list)
    temperature: list = field(default_factory=list)
    foot_vz: list = field(default_factory=list)  # vertical speed of the left and right sole, m/s
    xpos: list = field(default_factory=list)
    xquat: list = field(default_factory=list)
    events: list[EngineEvent] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        """Every series as an array, plus the upper jaw's opening (4-bar FK of the jaw)."""
        out = {k: np.array(v) for k, v in vars(self).items() if k not in ("events", "reference_q")}
        out["reference_q"] = resolve_references(self.reference_q)
        if len(self.show_q):
            out["upper_jaw"] = upper_jaw_angle(out["show_q"][:, JAW])
        return out


@dataclass
class TickOutput:
    """What one tick produces (paper: control input, show-function signals, audio triggers)."""

    time: float
    mode: str  # the active policy
    command: np.ndarray  # g_t of the active policy (COMMAND_NAMES[mode] order)
    show_targets: np.ndarray  # functional (SHOW_JOINTS order), rad
    show_actuator_targets: np.ndarray  # servo space, rad
    pd_targets: np.ndarray  # backbone (15), rad
    events: list[EngineEvent]


@dataclass
class RunSummary:
    sim_seconds: float
    wall_seconds: float
    ticks: int
    fell: bool
    switches: list[tuple[float, str]]
    events: list[EngineEvent]

    @property
    def real_time_factor(self) -> float:
        return self.sim_seconds / max(self.wall_seconds, 1e-9)


def walked_distance(log: TickLog, window_s: float = 1.0) -> tuple[float, float]:
    """(commanded, travelled) path length in metres while walking: the commanded path speed
    |(vx, vy)| integrated over the walking ticks, and the torso's travel summed over windows of
    ``window_s`` (long enough that the waddle's sideways sway, a few centimetres, averages out).
    A show's walk follows its path when the two agree."""
    A = log.arrays()
    if not len(A.get("time", [])):
        return 0.0, 0.0
    t, walking = A["time"], A["mode"] == "walk"
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    names = COMMAND_NAMES["walk"]
    vx, vy = (A["command"][:, names.index(k)] for k in ("vx", "vy"))
    commanded = float(np.sum(np.hypot(vx, vy)[walking]) * dt)
    step = max(1, int(round(window_s / dt))) if dt > 0 else 1
    travelled, xy = 0.0, A["torso_pos"][:, :2]
    for i in range(0, len(t) - step, step):
        if walking[i : i + step].all():
            travelled += float(np.linalg.norm(xy[i + step] - xy[i]))
    return commanded, travelled

"""The thermal log: a neck actuator's torque and temperature at the policy rate, as a CSV
(``time_s, torque_Nm, temperature_C``; a real robot log works as is), and its continuous pieces on
a uniform grid, which the fit (``olaf.eval.thermal_fit``) works on.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DT = 0.02  # s: the policy rate, 50 Hz (paper: "sampled at 50 Hz to match the policy rate")
COLUMNS = ("time_s", "torque_Nm", "temperature_C")


@dataclass
class ThermalLog:
    """A log at (ideally) 50 Hz: time (s), torque (N m), measured temperature (degC)."""

    time_s: np.ndarray
    torque: np.ndarray
    temperature: np.ndarray

    def __len__(self) -> int:
        return len(self.time_s)

    def slice(self, start: int, stop: int) -> ThermalLog:
        return ThermalLog(
            self.time_s[start:stop], self.torque[start:stop], self.temperature[start:stop]
        )


def read_log(path: str | Path) -> ThermalLog:
    """Read a CSV with the columns time_s, torque_Nm, temperature_C (any order, extra columns
    ignored)."""
    path = Path(path)
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(
                f"{path}: missing column(s) {missing}; a thermal log needs {list(COLUMNS)}"
            )
        rows = [[float(r[c]) for c in COLUMNS] for r in reader]
    if len(rows) < 10:
        raise ValueError(f"{path}: {len(rows)} rows; a fit needs a longer log")
    a = np.asarray(rows, dtype=np.float64)
    order = np.argsort(a[:, 0], kind="stable")
    return ThermalLog(a[order, 0], a[order, 1], a[order, 2])


def write_log(path: str | Path, log: ThermalLog) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for t, tau, temp in zip(log.time_s, log.torque, log.temperature, strict=True):
            w.writerow((f"{t:.4f}", f"{tau:.5f}", f"{temp:.3f}"))
    return path


def to_segments(log: ThermalLog, dt: float = DT, max_gap: float = 1.5) -> list[ThermalLog]:
    """Continuous pieces of the log on a uniform dt grid.

    A gap longer than ``max_gap * dt`` starts a new segment. A segment not already sampled at
    dt is resampled: torque linearly, temperature by holding the last reading (the sensor's
    quantised steps stay steps).
    """
    t = log.time_s
    breaks = np.flatnonzero(np.diff(t) > max_gap * dt) + 1
    out = []
    for seg in np.split(np.arange(len(t)), breaks):
        if len(seg) < 2:
            continue
        s = log.slice(seg[0], seg[-1] + 1)
        steps = np.diff(s.time_s)
        if np.all(np.abs(steps - dt) < 0.01 * dt):
            out.append(s)
            continue
        grid = np.arange(s.time_s[0], s.time_s[-1] + 0.5 * dt, dt)
        held = np.searchsorted(s.time_s, grid + 1e-6 * dt, side="right") - 1
        out.append(
            ThermalLog(grid, np.interp(grid, s.time_s, s.torque), s.temperature[held.clip(0)])
        )
    return out

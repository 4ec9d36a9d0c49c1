"""The costume on the jaw (paper, "Show Functions"): the torque its fabric puts on the jaw, and
the feedforward tau_ff(q) that compensates it, fitted to holding torques (``olaf.runtime.jaw_bench``
measures them)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CostumeModel:
    """Torque (N m, + opens) the costume's fabric puts on the jaw joint, q = 0 closed.

    - Tension: the 4-way-stretch fabric over the chin is tailored for a slightly open mouth, so
      closing stretches it and it pushes the jaw open; the push fades as the mouth opens and the
      fabric slackens: tension_torque * exp(-q / tension_decay).
    - Wrinkling: past wrinkle_onset the fabric at the mouth corners bunches against the boning
      and resists further opening, stiffening as it folds: -wrinkle_stiffness (q - onset)^2.

    Over the jaw's range the torque spans -0.37 to +0.25 N m: against a 3 N m/rad servo loop
    that is several degrees of jaw error, the tracking loss the paper reports.
    """

    tension_torque: float = 0.25  # N m at q = 0
    tension_decay: float = 0.20  # rad
    wrinkle_onset: float = 0.20  # rad
    wrinkle_stiffness: float = 2.5  # N m / rad^2

    def torque(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        fold = np.maximum(q - self.wrinkle_onset, 0.0)
        return (
            self.tension_torque * np.exp(-q / self.tension_decay) - self.wrinkle_stiffness * fold**2
        )

    def torque_at(self, q: float) -> float:
        """``torque`` of one angle in plain floats (the 600 Hz path: no numpy calls)."""
        fold = max(q - self.wrinkle_onset, 0.0)
        return self.tension_torque * math.exp(-q / self.tension_decay) - (
            self.wrinkle_stiffness * fold * fold
        )


@dataclass(frozen=True)
class JawFeedforward:
    """tau_ff(q) = c0 + c1 q + c_cos cos(q) (paper), N m in the jaw actuator."""

    c0: float = 0.0
    c1: float = 0.0
    c_cos: float = 0.0

    def torque(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        return self.c0 + self.c1 * q + self.c_cos * np.cos(q)


def fit_jaw_feedforward(q: np.ndarray, tau: np.ndarray) -> tuple[JawFeedforward, float]:
    """Least-squares fit of the holding torques; returns the model and its RMS residual (N m)."""
    q, tau = np.asarray(q, dtype=float), np.asarray(tau, dtype=float)
    A = np.stack((np.ones_like(q), q, np.cos(q)), axis=1)
    c, *_ = np.linalg.lstsq(A, tau, rcond=None)
    ff = JawFeedforward(*map(float, c))
    return ff, float(np.sqrt(np.mean((ff.torque(q) - tau) ** 2)))

"""The experiments' metrics as small pure functions on recorded arrays (numpy, time first).

Shapes: ``(T, N, ...)`` for T policy steps of N worlds; ``valid`` (T, N) is False on the steps
where a world fell (its state was already reset to the next episode's start).
"""

from __future__ import annotations

import math

import numpy as np
import torch

# ---------------------------------------------------------------------------------------------
# Tracking (paper "Tracking Performance")


def tracking_error_stats(abs_err: np.ndarray, valid: np.ndarray) -> dict:
    """Mean and std of |q - q_hat| over all backbone joints and time (the paper's metric), in
    degrees; also the std of the per-step joint mean and the per-joint means.

    abs_err: (T, N, J) radians.
    """
    e = np.degrees(abs_err[valid])  # (samples, J)
    if e.size == 0:
        nan = math.nan
        return {"mean_deg": nan, "std_deg": nan, "std_of_step_mean_deg": nan, "per_joint_deg": []}
    return {
        "mean_deg": float(e.mean()),
        "std_deg": float(e.std()),  # over all joint-time samples
        "std_of_step_mean_deg": float(e.mean(axis=1).std()),
        "per_joint_deg": e.mean(axis=0).tolist(),
        "per_joint_std_deg": e.std(axis=0).tolist(),
        "samples": int(e.size),
    }


def window_mean(x: np.ndarray, valid: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Trailing moving average over ``window`` steps along time, per world; a window with an
    invalid step is invalid. x: (T, N, ...). Returns (means (T-window+1, N, ...), valid)."""
    if window <= 1:
        return x, valid
    xv = np.where(valid.reshape(valid.shape + (1,) * (x.ndim - 2)), x, 0.0)
    c = np.cumsum(np.concatenate([np.zeros_like(xv[:1]), xv]), axis=0)
    cv = np.cumsum(np.concatenate([np.zeros((1,) + valid.shape[1:]), valid]), axis=0)
    means = (c[window:] - c[:-window]) / window
    ok = (cv[window:] - cv[:-window]) == window
    return means, ok


def velocity_tracking(
    v_xy: np.ndarray, g_xy: np.ndarray, yaw_rate: np.ndarray, g_yaw: np.ndarray, valid, window
) -> dict:
    """Torso velocity against the commanded path velocity, both in the path frame, averaged over
    one gait period (the waddle's sway and the bob cancel over a cycle) before the absolute
    error: what "walking at the commanded speed" means."""
    e, ok = window_mean(v_xy - g_xy, valid, window)
    ey, oky = window_mean((yaw_rate - g_yaw)[..., None], valid, window)
    norm = np.linalg.norm(e, axis=-1)[ok]
    return {
        "speed_error_mean_m_s": float(norm.mean()) if norm.size else math.nan,
        "speed_error_p95_m_s": float(np.percentile(norm, 95)) if norm.size else math.nan,
        "vx_error_mean_m_s": float(np.abs(e[..., 0][ok]).mean()) if norm.size else math.nan,
        "vy_error_mean_m_s": float(np.abs(e[..., 1][ok]).mean()) if norm.size else math.nan,
        "yaw_rate_error_mean_rad_s": float(np.abs(ey[..., 0][oky]).mean())
        if oky.any()
        else math.nan,
        "window_steps": int(window),
    }


def push_starts(time_left, time_left_before):
    """Where a push begins this step: its time left rose and is positive. The time left runs
    on below zero after a push and a reset zeroes it, which is a rise but no push (counting it
    would charge every fall to a push that never came)."""
    return (time_left > time_left_before + 1e-6) & (time_left > 0)


def push_survival(push_start: np.ndarray, fell: np.ndarray, window: int) -> dict:
    """A push is survived when the world does not fall within ``window`` steps after it starts.
    push_start, fell: (T, N) bool."""
    T = len(fell)
    c = np.cumsum(np.concatenate([np.zeros((1, fell.shape[1])), fell]), axis=0)
    t, n = np.nonzero(push_start)
    end = np.minimum(t + window, T)
    falls_after = c[end, n] - c[t, n]
    # Pushes too close to the end to be judged are left out.
    judged = t + window <= T
    survived = (falls_after == 0) & judged
    return {
        "pushes": int(judged.sum()),
        "survived": int(survived.sum()),
        "survival_rate": float(survived.sum() / judged.sum()) if judged.any() else math.nan,
        "window_steps": int(window),
    }


def commands_at_falls(fell: np.ndarray, command: np.ndarray, before: np.ndarray) -> np.ndarray:
    """The command g_t each world was tracking when it fell, one row per fall. fell: (T, N)
    bool; command: (T, N, D) recorded after each step; before: (N, D), the command before the
    first step. The row is the step before the fall's because the fall's reset draws the world
    a new command within the same step."""
    t, n = np.nonzero(fell)
    tracked = np.concatenate([before[None], command[:-1]])
    return tracked[t, n]


# ---------------------------------------------------------------------------------------------
# Gait-phase profiles and touchdowns (paper "Foot Impact", heel-toe)


def phase_profile(phase: np.ndarray, x: np.ndarray, valid: np.ndarray, bins: int):
    """Mean and std of x over the gait cycle, in ``bins`` equal phase bins. phase, x, valid:
    (T, N). Returns (centres (bins,), mean (bins,), std (bins,))."""
    idx = np.floor(np.mod(phase, 1.0) * bins).astype(int).clip(0, bins - 1)[valid]
    xv = x[valid]
    count = np.bincount(idx, minlength=bins).astype(float)
    s = np.bincount(idx, weights=xv, minlength=bins)
    s2 = np.bincount(idx, weights=xv * xv, minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = s / count
        std = np.sqrt(np.maximum(s2 / count - mean**2, 0.0))
    return (np.arange(bins) + 0.5) / bins, mean, std


def swing_window(ref_contact_profile: np.ndarray, margin_bins: int) -> np.ndarray:
    """Bin indices (in order, wrapping around the cycle) of one swing phase: from ``margin_bins``
    before lift-off to ``margin_bins`` after touchdown, from the reference contact profile (the
    fraction of samples in contact per bin)."""
    swing = ref_contact_profile < 0.5
    bins = len(swing)
    if not swing.any() or swing.all():
        return np.arange(bins)
    # The first swing bin after a stance bin is the lift-off.
    lift = next(i for i in range(bins) if swing[i] and not swing[i - 1])
    length = 0
    while swing[(lift + length) % bins]:
        length += 1
    return (lift - margin_bins + np.arange(length + 2 * margin_bins)) % bins


def central_difference(x: np.ndarray, dt: float) -> np.ndarray:
    """d/dt along time (first axis); one-sided at the ends."""
    return np.gradient(x, dt, axis=0)


def touchdowns(contact: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, ...]:
    """(t, n, foot) of each touchdown: in contact at step t, not at t - 1, both steps valid.
    contact: (T, N, 2) bool."""
    c = contact.astype(bool)
    v = valid[1:] & valid[:-1]
    onset = c[1:] & ~c[:-1] & v[..., None]
    t, n, f = np.nonzero(onset)
    return t + 1, n, f


def speed_before(foot_vz: np.ndarray, t: np.ndarray, n: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Each touchdown's downward sole speed at the end of the policy step before it (>= 0)."""
    return np.maximum(-foot_vz[t - 1, n, f], 0.0)


def touchdown_speeds(
    foot_vz: np.ndarray, foot_dvz_sq: np.ndarray, contact: np.ndarray, valid: np.ndarray
) -> dict:
    """Per touchdown: the sole's downward speed just before contact (its vz at the end of the
    last policy step before the one in which contact begins: at most 20 ms before contact) and
    the impact's velocity change sqrt(sum dv_z^2) over the touchdown step and the next (600 Hz
    substeps)."""
    t, n, f = touchdowns(contact, valid)
    keep = t + 1 < len(foot_vz)
    t, n, f = t[keep], n[keep], f[keep]
    speed = speed_before(foot_vz, t, n, f)
    dv = np.sqrt(foot_dvz_sq[t, n, f] + foot_dvz_sq[t + 1, n, f])
    return {
        "touchdowns": int(len(t)),
        "speed_mean_m_s": float(speed.mean()) if len(t) else math.nan,
        "speed_p95_m_s": float(np.percentile(speed, 95)) if len(t) else math.nan,
        "impact_dv_mean_m_s": float(dv.mean()) if len(t) else math.nan,
        "impact_dv_p95_m_s": float(np.percentile(dv, 95)) if len(t) else math.nan,
    }


def footfall_sound_level_db(
    foot_vz: np.ndarray, contact: np.ndarray, valid: np.ndarray, dt: float
) -> float:
    """Footfall sound level on the velocity model: 10 log10 of the mean of (touchdown speed)^2
    per second of run, in dB re 1 m^2/s^3, from the contacts alone (not a reward's quantity).

    A foot stopped by the same foam on the same floor radiates a pressure pulse whose amplitude
    scales with its impact speed (the contact time is set by the contact's stiffness, so the
    deceleration, and with it the radiated pressure, is proportional to the speed; Richards et
    al., J. Sound Vib. 1979): a footfall's acoustic energy ~ v^2, and the run's mean power ~ the
    footfalls' sum of v^2 over the run time. Halving every touchdown speed lowers the level by
    6 dB. The speed is the sole's downward speed at the end of the last policy step before the
    one in which it touches the ground (``touchdown_speeds``): at most 20 ms before contact, so
    braking in those last 20 ms is not seen.

    foot_vz: (T, N, 2) sole vertical speeds at the end of each policy step; dt: its length (s).
    """
    speed = speed_before(foot_vz, *touchdowns(contact, valid))
    duration = np.sum(valid) * dt  # world-seconds
    power = np.sum(speed**2) / max(duration, 1e-12)
    return 10.0 * math.log10(max(power, 1e-30))


def reward_acceleration_level_db(
    foot_dvz_sq: np.ndarray, contact: np.ndarray, valid: np.ndarray, dt: float, substeps: int
) -> float:
    """The impact reward's own quantity as a level: 10 log10 of the mean acoustic power, up to a
    constant, from the feet's vertical accelerations while they touch the ground (an
    acceleration-noise model; a drop in it is nearly guaranteed by training on it, which is why
    ``footfall_sound_level_db`` is the sound measure).

    Impact noise is dominated by "acceleration noise" (Richards et al., J. Sound Vib. 1979): a
    body stopped abruptly radiates a pressure pulse proportional to its acceleration, so the
    radiated energy scales with the integral of a_z^2. At the physics rate, a_z = dv_z / h, so
    energy ~ sum dv_z^2 / h over the substeps; the mean power over the run is that over the run
    time, and its level in dB re 1 (m/s^2)^2. A microphone's level averages power the same way,
    so the difference between two policies is comparable to the paper's 13.5 dB (same feet,
    same floor; spectrum and A-weighting ignored). Only steps with the foot in contact count:
    swing accelerations radiate nothing audible.

    foot_dvz_sq: (T, N, 2) per-step sums over the ``substeps`` physics steps of dv_z^2
    (m^2/s^2); dt: the policy step (s).
    """
    mask = contact.astype(bool) & valid[..., None]
    energy = np.sum(np.where(mask, foot_dvz_sq, 0.0)) / (dt / substeps)
    duration = np.sum(valid) * dt  # world-seconds
    power = energy / max(duration, 1e-12)
    return 10.0 * math.log10(max(power, 1e-30))


# ---------------------------------------------------------------------------------------------
# Foot orientation


def sole_pitch_from_quat(quat: torch.Tensor) -> torch.Tensor:
    """Pitch of a sole frame (w, x, y, z quaternions, x forward) about its lateral axis:
    atan2(-R_20, R_22), + heel up (toe down), the convention of docs/reference.md."""
    w, x, y, z = quat.unbind(-1)
    r20 = 2.0 * (x * z - w * y)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    return torch.atan2(-r20, r22)


def sole_pitch_of_qpos(model, qpos: np.ndarray, site_ids) -> np.ndarray:
    """Sole pitch (..., sites) of robots placed at qpos (..., nq) by C MuJoCo forward kinematics
    (post-processing of recorded reference poses)."""
    import mujoco

    data = mujoco.MjData(model)
    flat = qpos.reshape(-1, qpos.shape[-1])
    out = np.empty((len(flat), len(site_ids)))
    for i, q in enumerate(flat):  # samples of recorded poses, after the run
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        R = data.site_xmat[site_ids].reshape(-1, 3, 3)
        out[i] = np.arctan2(-R[:, 2, 0], R[:, 2, 2])
    return out.reshape(qpos.shape[:-1] + (len(site_ids),))

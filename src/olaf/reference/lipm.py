"""Balance model of the walk: the linear inverted pendulum (cart-table) and its zero-moment point.

``periodic_com`` solves the periodic LIPM exactly: the CoM trajectory whose ZMP equals a periodic
ZMP reference, in a path frame that moves with a constant twist (vx, vy, yaw rate). It is the
steady cycle that Kajita's ZMP preview controller converges to; ``preview_control`` implements that
controller (used by the tests to check the periodic solution against it).

Complex notation: a horizontal point (x, y) is the complex number x + iy. A point c^P in a frame
turning at rate w and moving at v (in its own axes) has world acceleration, in the frame's axes,
    a^P = c'' + 2 i w c' - w^2 c + i w v,
and the cart-table ZMP is p = c - h(t) a^P with h = z_c / (g + z_c'') (ground at z = 0).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

GRAVITY = 9.81


def spectral_derivatives(c: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives of a periodic, uniformly sampled signal."""
    M = c.shape[0]
    om = 2 * np.pi * np.fft.fftfreq(M, d=period / M)
    C = np.fft.fft(c)
    return np.fft.ifft(1j * om * C), np.fft.ifft(-(om**2) * C)


def path_frame_accel(c, dc, ddc, yaw_rate: float, v: complex):
    """World acceleration of a point given in the moving path frame, in the frame's axes."""
    w = yaw_rate
    return ddc + 2j * w * dc - w**2 * c + 1j * w * v


def periodic_com(
    zmp: np.ndarray,
    h: np.ndarray,
    period: float,
    yaw_rate: float,
    v: complex,
    tol: float = 1e-10,
    max_iter: int = 200,
) -> np.ndarray:
    """CoM samples c^P (complex, (M,)) whose cart-table ZMP is `zmp` (complex (M,), path frame).

    h (M,) = z_c / (g + z_c'') per sample. With constant h the solution is one division per
    Fourier harmonic, c_k = p_k / (1 + h (W_k + w)^2) (plus the centripetal term at k = 0); a
    varying h (the torso bob) is handled by a fixed-point iteration on the remainder, which
    contracts by about max|h - mean h| / mean h per iteration.
    """
    M = zmp.shape[0]
    om = 2 * np.pi * np.fft.fftfreq(M, d=period / M)
    h0 = float(np.mean(h))
    denom = 1.0 + h0 * (om + yaw_rate) ** 2
    c = zmp.astype(complex)
    for _ in range(max_iter):
        dc, ddc = spectral_derivatives(c, period)
        a = path_frame_accel(c, dc, ddc, yaw_rate, v)
        rhs = np.fft.fft(zmp + (h - h0) * a)
        rhs[0] += h0 * 1j * yaw_rate * v * M
        c_new = np.fft.ifft(rhs / denom)
        done = np.max(np.abs(c_new - c)) < tol
        c = c_new
        if done:
            break
    else:
        raise RuntimeError(
            "periodic LIPM: the fixed-point iteration did not converge (bob too large?)"
        )
    return c


def zmp_of(c: np.ndarray, h: np.ndarray, period: float, yaw_rate: float, v: complex) -> np.ndarray:
    """Cart-table ZMP of a periodic CoM c^P (complex samples), in the path frame."""
    dc, ddc = spectral_derivatives(c, period)
    return c - h * path_frame_accel(c, dc, ddc, yaw_rate, v)


class FourierSeries:
    """Evaluate a periodic signal (and its derivatives) from uniform samples at any time.

    Harmonics above `max_harmonic` are dropped: the CoM's spectrum falls off as k^-4 (the ZMP
    reference is continuous, the pendulum divides by 1 + h W^2), so they are far below 1e-6 m."""

    def __init__(self, samples: np.ndarray, period: float, max_harmonic: int = 96):
        M = samples.shape[0]
        self.period = period
        coef = np.fft.fft(samples, axis=0) / M
        K = min(max_harmonic, (M - 1) // 2)
        self.K = K
        # coefficients of harmonics 0..K and -1..-K; an even M's Nyquist term is split in two
        pos = coef[: K + 1].copy()
        neg = coef[M - K :][::-1].copy() if K > 0 else coef[:0]
        if M % 2 == 0 and K == M // 2 - 1 and max_harmonic >= M // 2:
            nyq = coef[M // 2] * 0.5
            pos, neg = np.append(pos, nyq), np.append(neg, nyq)
            self.K = K + 1
        self.pos, self.neg = pos, neg

    def __call__(self, t: np.ndarray, derivative: int = 0) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        base = np.exp(2j * np.pi * t / self.period)
        powers = np.cumprod(
            np.concatenate([np.ones((t.size, 1)), np.repeat(base[:, None], self.K, 1)], 1), 1
        )
        k = np.arange(self.K + 1)
        w = 2 * np.pi * k / self.period
        # einsum, not @: complex BLAS matrix-vector products are slow here (thread start-up)
        out = np.einsum("nk,k->n", powers, self.pos * (1j * w) ** derivative)
        return out + np.einsum(
            "nk,k->n", np.conj(powers[:, 1:]), self.neg * (-1j * w[1:]) ** derivative
        )


# --- Kajita's ZMP preview control (cart-table model, jerk input) ---------------------------------


def preview_gains(dt: float, z_c: float, n_preview: int, q: float = 1.0, r: float = 1e-6):
    """Gains of Kajita's preview servo (Kajita et al., ICRA 2003; Katayama's incremental design).

    Control law: u_k = -G_i sum_{i<=k} (p_i - p_ref_i) - G_x x_k - sum_{j=1..N} G_p[j-1] p_ref_{k+j}
    for the cart-table state x = (c, c', c''), jerk input u and ZMP p = c - z_c / g c''.
    """
    A = np.array([[1.0, dt, dt**2 / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([[dt**3 / 6], [dt**2 / 2], [dt]])
    C = np.array([[1.0, 0.0, -z_c / GRAVITY]])
    At = np.block([[np.eye(1), C @ A], [np.zeros((3, 1)), A]])
    Bt = np.vstack([C @ B, B])
    Q = np.zeros((4, 4))
    Q[0, 0] = q
    P = scipy.linalg.solve_discrete_are(At, Bt, Q, np.array([[r]]))
    S = r + (Bt.T @ P @ Bt).item()
    K = (Bt.T @ P @ At) / S
    Ac = At - Bt @ K
    X = -Ac.T @ P @ np.array([[1.0], [0.0], [0.0], [0.0]])
    Gp = np.zeros(n_preview)
    Gp[0] = -K[0, 0]
    for j in range(1, n_preview):
        Gp[j] = ((Bt.T @ X) / S).item()
        X = Ac.T @ X
    return K[0, 0], K[0, 1:], Gp, A, B, C


def preview_control(zmp_ref: np.ndarray, dt: float, z_c: float, preview_time: float = 1.6):
    """CoM (K, 2) and ZMP (K, 2) tracking a world ZMP reference (K, 2) sampled at dt, starting at
    rest over its first point (x and y are independent cart-tables)."""
    n_prev = int(round(preview_time / dt))
    Gi, Gx, Gp, A, B, C = preview_gains(dt, z_c, n_prev)
    K = zmp_ref.shape[0]
    padded = np.vstack([zmp_ref, np.repeat(zmp_ref[-1:], n_prev + 1, axis=0)])
    x = np.zeros((3, 2))
    x[0] = zmp_ref[0]
    err = np.zeros(2)
    com, zmp = np.empty((K, 2)), np.empty((K, 2))
    for k in range(K):
        com[k], zmp[k] = x[0], (C @ x)[0]
        err += zmp[k] - zmp_ref[k]
        u = -Gi * err - Gx @ x - Gp @ padded[k + 1 : k + 1 + n_prev]
        x = A @ x + B @ u[None, :]
    return com, zmp

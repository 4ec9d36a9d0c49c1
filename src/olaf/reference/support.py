"""Support region of the feet and the ZMP's margin to it."""

from __future__ import annotations

import numpy as np


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise hull vertices of 2D points (Andrew's monotone chain)."""
    pts = sorted({(round(float(x), 12), round(float(y), 12)) for x, y in points})
    if len(pts) <= 2:
        return np.array(pts).reshape(-1, 2)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    upper: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _segment_distance(p, a, b) -> float:
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-30), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * ab)))


def support_margin(point: np.ndarray, contacts: np.ndarray) -> float:
    """Signed distance (m) of a point to the convex hull of contact points: positive inside.

    A hull of one or two points (a foot on one sphere pair only) has no interior: the margin is
    minus the distance to it (zero at best)."""
    hull = convex_hull(contacts)
    if len(hull) == 0:
        return -np.inf
    if len(hull) == 1:
        return -float(np.linalg.norm(point - hull[0]))
    if len(hull) == 2:
        return -_segment_distance(point, hull[0], hull[1])
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.stack([edges[:, 1], -edges[:, 0]], 1) / np.linalg.norm(
        edges, axis=1, keepdims=True
    )
    signed = ((hull - point) * normals).sum(1)  # >= 0 for every edge when inside (ccw hull)
    if (signed >= 0).all():
        return float(signed.min())
    return -min(
        _segment_distance(point, hull[i], hull[(i + 1) % len(hull)]) for i in range(len(hull))
    )


def contact_points(sphere_centres: np.ndarray, radius: float, tol: float = 1e-4) -> np.ndarray:
    """Ground contact points (k, 2) of the spheres (m, 3) that touch the ground (within tol)."""
    touching = sphere_centres[:, 2] - radius < tol
    return sphere_centres[touching, :2]

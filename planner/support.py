"""Support regions as half-planes ``A p <= d`` (19): one foot, or the hull of two.

A foot is its ankle-point position and yaw; its sole rectangle about that point
is ``x in [back, front]``, ``y in [-half_width, half_width]`` in the foot frame
(the E2-DR-class model's sole: back 0.08 m, front 0.14 m, half width 0.06 m).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

import numpy as np
import numpy.typing as npt


class Foot(NamedTuple):
    """A footstep: ankle point on the ground [m] and yaw [rad]."""

    x: float
    y: float
    yaw: float = 0.0

    @property
    def xy(self) -> np.ndarray:
        """Ankle point [m], (2,)."""
        return np.array([self.x, self.y])


class Sole(NamedTuple):
    """Sole rectangle about the ankle point, foot frame [m]; ``margin`` shrinks it."""

    back: float = 0.08
    front: float = 0.14
    half_width: float = 0.06
    margin: float = 0.0


class HalfPlanes(NamedTuple):
    """``A @ p <= d`` for 2-D points p."""

    A: np.ndarray  # (m, 2)
    d: np.ndarray  # (m,)

    def contains(self, p: npt.ArrayLike, tol: float = 1e-9) -> np.ndarray:
        """Whether each point is inside (to ``tol``)."""
        p = np.atleast_2d(p)
        return np.all(p @ self.A.T <= self.d + tol, axis=-1)

    def violation(self, p: npt.ArrayLike) -> np.ndarray:
        """Largest ``A p - d`` per point [m] (<= 0 inside)."""
        return np.max(np.atleast_2d(p) @ self.A.T - self.d, axis=-1)


def corners(foot: Foot, sole: Sole) -> np.ndarray:
    """World-frame corners (4, 2) of a foot's (shrunk) sole, counter-clockwise."""
    b, f, h = sole.back - sole.margin, sole.front - sole.margin, sole.half_width - sole.margin
    local = np.array([[-b, -h], [f, -h], [f, h], [-b, h]])
    c, s = math.cos(foot.yaw), math.sin(foot.yaw)
    return local @ np.array([[c, s], [-s, c]]) + foot.xy


def hull(points: npt.ArrayLike) -> HalfPlanes:
    """Half-planes of the convex hull of 2-D points (monotone chain, no degenerate edges)."""
    ring = hull_vertices(points)
    edges = np.concatenate((ring[1:], ring[:1])) - ring
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)  # outward for CCW
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return HalfPlanes(normals, np.einsum("ij,ij->i", normals, ring))


def hull_vertices(points: npt.ArrayLike) -> np.ndarray:
    """Counter-clockwise vertices (k, 2) of the convex hull of 2-D points."""
    pts = sorted({(round(float(x), 12), round(float(y), 12)) for x, y in np.asarray(points)})

    def cross(o, a, b) -> float:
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
    return np.array(lower[:-1] + upper[:-1])  # counter-clockwise


@lru_cache(maxsize=256)
def region(feet: tuple[Foot, ...], sole: Sole) -> HalfPlanes:
    """Support region of one foot (single support) or the hull of two (double support)."""
    return hull(np.concatenate([corners(f, sole) for f in feet]))


@lru_cache(maxsize=256)
def polygon(feet: tuple[Foot, ...], sole: Sole) -> np.ndarray:
    """Support polygon vertices (CCW) of one foot or of two."""
    return hull_vertices(np.concatenate([corners(f, sole) for f in feet]))


def project(p: Sequence[float] | np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Closest point of the convex polygon ``vertices`` (CCW) to p (p itself if inside).

    In plain floats: called for every tick's ZMP on polygons of 4 to 8 vertices, where
    numpy's per-call cost was most of the time (the same operations, the same result).
    """
    px, py = float(p[0]), float(p[1])
    ring = vertices.tolist()
    n = len(ring)
    edges = [(ring[(i + 1) % n][0] - ring[i][0], ring[(i + 1) % n][1] - ring[i][1])
             for i in range(n)]
    rel = [(px - x, py - y) for x, y in ring]
    if all(ex * ry - ey * rx >= 0.0 for (ex, ey), (rx, ry) in zip(edges, rel, strict=True)):
        return np.array([px, py])
    best, best_d = None, math.inf
    for (x, y), (ex, ey), (rx, ry) in zip(ring, edges, rel, strict=True):
        s = min(max((rx * ex + ry * ey) / (ex * ex + ey * ey), 0.0), 1.0)
        cx, cy = x + s * ex, y + s * ey
        d = (cx - px) * (cx - px) + (cy - py) * (cy - py)  # not ** 2: pow rounds otherwise
        if d < best_d:
            best, best_d = (cx, cy), d
    return np.array(best)


def distance_outside(p: npt.ArrayLike, vertices: np.ndarray) -> float:
    """Distance [m] from p to the polygon (0 inside)."""
    q = np.asarray(p, float)
    return float(np.linalg.norm(project(q, vertices) - q))

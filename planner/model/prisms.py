"""Vertical prisms over convex polygons, the shape of no-fly zones and link shadows: their faces as
half-spaces, and whether a point lies inside."""

from __future__ import annotations

import numpy as np


def prism_faces(polygon_m, z_min_m: float, z_max_m: float) -> list[tuple[np.ndarray, float]]:
    """(a, b) per face of the prism over the convex polygon (x, y [m], either orientation) between
    the two heights [m]: a point p lies outside the face's side where a . p >= b (a the outward unit
    normal). The polygon's sides first, then the top and the bottom."""
    pts = np.asarray(polygon_m, dtype=float)
    area = 0.5 * np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1])
    if area < 0:
        pts = pts[::-1]
    faces = []
    for k in range(len(pts)):
        a, b = pts[k], pts[(k + 1) % len(pts)]
        normal = np.array([b[1] - a[1], a[0] - b[0], 0.0])
        normal /= np.linalg.norm(normal)
        faces.append((normal, float(normal[:2] @ a)))
    faces.append((np.array([0.0, 0.0, 1.0]), float(z_max_m)))
    faces.append((np.array([0.0, 0.0, -1.0]), -float(z_min_m)))
    return faces


def inside_prism(faces, point_m, margin_m: float = 0.0) -> bool:
    """Whether ``point_m`` lies inside the prism of ``faces`` grown by ``margin_m`` on every side."""
    p = np.asarray(point_m, dtype=float)
    return all(float(a @ p) < b + margin_m for a, b in faces)


def outside_bigm(normal: np.ndarray, offset: float, bounds: np.ndarray) -> float:
    """The big-M of "a . p >= b unless the face is not the one kept": b less the least a . p over the
    box ``bounds`` (3, 2) [m] of p (0 where every point of the box is outside already)."""
    low = float(np.sum(np.where(normal >= 0, normal * bounds[:, 0], normal * bounds[:, 1])))
    return max(offset - low, 0.0)


def box_meets_prism(bounds: np.ndarray, faces) -> bool:
    """Whether the box ``bounds`` (3, 2) [m] can hold a point inside the prism: no face has the whole box
    outside it (a quick test, exact for the box against each half-space)."""
    return all(outside_bigm(a, b, bounds) > 0.0 for a, b in faces)

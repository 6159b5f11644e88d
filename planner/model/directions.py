"""Unit vectors xi_kl of eq. (5) for the speed (2)-(4) and connectivity (57) polytopes.

Taken literally, eq. (5) repeats the downward pole and misses the upward one. As the reading notes
prescribe, theta_k = 2 pi k / D (k = 1..D) and phi over [0, pi] in steps of 2 pi / D, inclusive, with
the duplicate poles dropped: for D = 8 that is 26 distinct directions.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def unit_directions(d: int) -> np.ndarray:
    """(n, 3) distinct unit vectors xi_kl of eq. (5) for the even discretisation level ``d`` >= 4."""
    if d < 4 or d % 2:
        raise ValueError(f"discretisation level {d} must be an even integer >= 4")
    out = [np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])]
    for l in range(1, d // 2):
        phi = 2 * np.pi * l / d
        for k in range(1, d + 1):
            theta = 2 * np.pi * k / d
            out.append(np.array([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)]))
    vecs = np.round(np.array(out), 15)
    return vecs


def polytope_vertices(directions: np.ndarray) -> np.ndarray:
    """(k, 3) corners of the polytope {v : v . xi <= 1 for all xi}, enumerated exactly: each solves
    three active facet equations and satisfies all the others."""
    from itertools import combinations

    corners = []
    for a, b, c in combinations(range(len(directions)), 3):
        m = directions[[a, b, c]]
        if abs(np.linalg.det(m)) < 1e-9:
            continue
        v = np.linalg.solve(m, np.ones(3))
        if np.all(directions @ v <= 1.0 + 1e-9):
            corners.append(v)
    return np.unique(np.round(np.array(corners), 12), axis=0)


def polytope_factor(directions: np.ndarray) -> float:
    """Largest |v| / V over the polytope {v : v . xi <= V for all xi} (its corners' radius).

    The speed constraint (2) bounds the polytope, not the sphere: a plan may fly this factor faster
    than V_max (1.1589 for D = 8).
    """
    directions = np.ascontiguousarray(directions, dtype=float)
    return _factor_of(directions.tobytes(), directions.shape)


@lru_cache(maxsize=32)
def _factor_of(raw: bytes, shape: tuple) -> float:
    """:func:`polytope_factor` of the directions held in ``raw`` (the corners' enumeration takes 0.2 s
    for D = 8, and every model build, check and start asks for it)."""
    directions = np.frombuffer(raw, dtype=float).reshape(shape)
    return max(1.0, float(np.linalg.norm(polytope_vertices(directions), axis=1).max()))

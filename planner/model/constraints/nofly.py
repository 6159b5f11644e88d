"""No-fly zones: vertical prisms over convex polygons, each kept out of by a disjunction over its
faces (the paper's "unions of convex sets", Section 3.5). For each face f with outward normal a_f:
a_f . p >= b_f - M_f (1 - delta_f), sum_f delta_f >= 1."""

from __future__ import annotations

import numpy as np
import pyomo.environ as pyo

from planner.model.prisms import outside_bigm, prism_faces


def zone_faces(zone) -> list[tuple[np.ndarray, float]]:
    """(a, b) per face: a point p is outside the face's half-space side when a . p >= b."""
    return prism_faces(zone.polygon_m, zone.z_min_m, zone.z_max_m)


def add_nofly(m, data) -> None:
    zones = data.scenario.no_fly_zones
    if not zones:
        return
    P = list(data.vehicles)
    steps = range(1, data.n + 1)
    index = [(z, f) for z, zone in enumerate(zones) for f in range(len(zone_faces(zone)))]
    faces = {z: zone_faces(zone) for z, zone in enumerate(zones)}
    m.nofly__delta = pyo.Var(P, steps, index, domain=pyo.Binary)

    def bigm(p, i, z, f):
        a, b = faces[z][f]
        return outside_bigm(a, b, data.position_bounds[p, i])

    m.nofly__face = pyo.Constraint(P, steps, index, rule=lambda _, p, i, z, f: (
        sum(float(faces[z][f][0][d]) * m.vehicle__pos[p, i, d] for d in range(3) if faces[z][f][0][d] != 0)
        >= faces[z][f][1] - bigm(p, i, z, f) * (1 - m.nofly__delta[p, i, z, f])))
    m.nofly__outside = pyo.Constraint(P, steps, range(len(zones)), rule=lambda _, p, i, z: (
        sum(m.nofly__delta[p, i, z, f] for f in range(len(faces[z]))) >= 1))

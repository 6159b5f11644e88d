"""Link shadows: no data over a link to a base station from inside one of its shadows
(planner.model.link_shadows), (57) in [GJ] made aware of the terrain's radio holes the loop found.

For shadow s of base b, vehicle p and step i, with faces f (outward normal a_f, offset b_f) and the
link binary b_con[p, b, i] of (57): a_f . p_pi >= b_f - M_f (1 - delta_pisf), sum_f delta_pisf >=
b_con[p, b, i]: where the link may carry data, the vehicle is outside the prism through one face (the
no-fly disjunction of Section 3.5, required only while the link is on). Skipped where the vehicle's
position bounds at step i cannot meet the prism, or where the prism lies beyond the reach of (57)'s
polytope, corners included (the link is off there anyway).
"""

from __future__ import annotations

import pyomo.environ as pyo
from shapely.geometry import Point, Polygon

from planner.model.prisms import box_meets_prism, outside_bigm


def shadow_index(data) -> list[tuple[int, int, int]]:
    """(vehicle, step, shadow) where the constraint binds: the bounds meet the prism, within (57)'s reach."""
    names = data.scenario.node_names
    out = []
    for z, shadow in enumerate(data.link_shadows):
        b = names.index(shadow.base)
        faces = shadow.faces()
        base = data.base_position(b)
        away_m = Polygon(shadow.polygon_m).distance(Point(base[0], base[1]))  # 0 where the base is inside
        for p in data.vehicles:
            for i in range(1, data.n + 1):
                if away_m > float(data.r_con_m[p, b, i]) * data.con_factor:
                    continue  # beyond (57)'s polytope, corners included: the link is off there anyway
                if box_meets_prism(data.position_bounds[p, i], faces):
                    out.append((p, i, z))
    return out


def add_link_shadows(m, data) -> None:
    if not data.link_shadows:
        return
    index = shadow_index(data)
    if not index:
        return
    faces = {z: shadow.faces() for z, shadow in enumerate(data.link_shadows)}
    base_of = {z: data.scenario.node_names.index(shadow.base) for z, shadow in enumerate(data.link_shadows)}
    face_index = [(p, i, z, f) for p, i, z in index for f in range(len(faces[z]))]
    m.shadows__delta = pyo.Var(face_index, domain=pyo.Binary)

    def face(_, p, i, z, f):
        a, b = faces[z][f]
        big = outside_bigm(a, b, data.position_bounds[p, i])
        return (sum(float(a[d]) * m.vehicle__pos[p, i, d] for d in range(3) if a[d] != 0)
                >= b - big * (1 - m.shadows__delta[p, i, z, f]))

    m.shadows__face = pyo.Constraint(face_index, rule=face)
    m.shadows__outside = pyo.Constraint(index, rule=lambda _, p, i, z: (
        sum(m.shadows__delta[p, i, z, f] for f in range(len(faces[z]))) >= m.connectivity__b[p, base_of[z], i]))

"""Named safety margins of the constructed plans, each with the one meaning it has.

A constructed plan must hold the MILP's constraints with room to spare, because HiGHS completes it
with the positions fixed and rounds nothing: every check a construction makes keeps a margin inside
the limit it checks. They are collected here so that one meaning has one name.
"""

from dataclasses import dataclass

#: inside R_con when judging that a node at a given position is in range of another (57), on positions
#: that the trajectory LP will then hold with its own LP_RANGE_MARGIN_M
IN_RANGE_MARGIN_M = 1.0
#: inside R_con for relay points chosen by the relay LP (it keeps the links to the server and to the
#: base): one metre more than the trajectory LP keeps, so that its solution satisfies the LP's rows
RELAY_POINT_MARGIN_M = 2.0
#: inside R_con for the step simulation's relay geometry (planner.strategy.construct): its positions
#: are sampled, not optimised, so the margin covers the zig-zag of a loitering relay
SIMULATION_RANGE_MARGIN_M = 40.0
#: half-side of the squares around reference positions inside which the trajectory LP's terrain rows
#: are exact restrictions (planner.strategy.trajectory) [m]
TRUST_SQUARE_M = 60.0
#: the narrower squares tried, in turn, where the LP over TRUST_SQUARE_M is infeasible [m]: fewer TIN
#: planes meet a smaller square, and each is extrapolated less far, so next to steep triangles (a
#: plateau's edge beside a waypoint) the restriction leaves room to climb that the wide one does not
NARROW_TRUST_SQUARES_M = (20.0, 5.0)

# the trajectory LP's own margins (planner.strategy.trajectory)
LP_CUBE_MARGIN_M = 0.5        # inside the waypoint cubes
LP_TERRAIN_MARGIN_M = 1.0     # above TIN + d_TIN
LP_SPEED_MARGIN = 1e-3        # relative, below V_max and above V_min / alpha
LP_SEPARATION_MARGIN_M = 1.0  # beyond the safety distance
LP_RANGE_MARGIN_M = 1.0       # inside R_con
LP_NOFLY_MARGIN_M = 1.0       # outside a no-fly zone's face


@dataclass(frozen=True)
class LpMargins:
    """The trajectory LP's margins, as one set: the named ones above by default; ``EXACT_LP`` (none)
    for a timing taken from a plan of the MILP itself, whose visits and speeds lie on the limits
    (there is no room for a margin on a leg flown at its least steps; HiGHS's completion, with its own
    feasibility tolerance, is then the check)."""

    cube_m: float = LP_CUBE_MARGIN_M
    terrain_m: float = LP_TERRAIN_MARGIN_M
    speed: float = LP_SPEED_MARGIN
    separation_m: float = LP_SEPARATION_MARGIN_M
    range_m: float = LP_RANGE_MARGIN_M
    nofly_m: float = LP_NOFLY_MARGIN_M


LP_MARGINS = LpMargins()
EXACT_LP = LpMargins(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
#: the last resort where the margins above leave no room at all: a tenth of each (a generated landing
#: site 0.9 m above TIN + d_TIN at the best corner of its cube, less than the cube's and the terrain's
#: margins together, made every timing infeasible; HiGHS's completion is then the check)
TIGHT_LP = LpMargins(0.05, 0.1, 1e-4, 0.1, 0.1, 0.1)
#: outside a no-fly zone's polygon for the detours of reference tracks (planner.strategy.timing) [m]
DETOUR_MARGIN_M = 30.0
#: above a link shadow's top where a constructed plan climbs out of it to upload (planner.strategy.ferry) [m]
SHADOW_CLIMB_MARGIN_M = 10.0

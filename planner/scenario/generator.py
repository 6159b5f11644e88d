"""Seeded families of scenarios nobody tuned for: ordinary scenario files, each kept only if it passes
every check of ``dtnplan scenario check`` (planner.scenario.checks.check_scenario).

A family (:data:`FAMILIES`) gives the ranges a scenario is drawn from: UAVs of different speeds and
buffers, tasks of a few waypoints 150-250 m above the ground (a span of a line, or one point), one or two
base stations on masts, sometimes a no-fly zone, a data delay t_delay, and a horizon set from the
mission's lower bound (planner.bounds.mission) times a slack factor, so that the horizon neither gives
the plan away nor forbids it. The terrain is the built-in one (written in ENU form) or the real DEM
``sample:jacksboro`` (written in geographic form, every height above the ground, as an inspection team
writes it), over a sub-box of a few kilometres.

Seed ``s`` of a family always gives the same file: the draw uses ``numpy.random.default_rng((family
index, s))``, and a draw that fails a check is followed by the next draw of the same generator, up to
:data:`MAX_ATTEMPTS`. Positions are rounded (0.1 m, 1e-6 degrees) before the checks, so what was checked
is what is written.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomli_w

from planner.bounds.mission import bounds_hold, mission_lower_bound
from planner.model.data import PlannerData
from planner.scenario.checks import check_scenario
from planner.scenario.files import load_scenario
from planner.scenario.schema import TerrainSource, free_space_range_m
from planner.scenario.terrain_setup import dem_and_frame, scenario_terrain
from terrain import BUILTIN_BOX, Box, load_terrain
from terrain.atomic import atomic_path
from terrain.errors import DtnplanError

#: draws of one seed before it gives up (each a full set of positions and the checks)
MAX_ATTEMPTS = 40
#: how far every position keeps from the box's edges [m] (a geographic box's ENU rectangle is a little smaller)
EDGE_MARGIN_M = 150.0
#: heights above the ground [m] of the waypoints (per task), the lowest start and the landing
TASK_AGL_M = (150.0, 250.0)
START_AGL_M = 150.0
#: vehicles start stacked at one place this far apart in height [m] (above the safety distance's 50 m)
START_STACK_M = 75.0
#: base station masts [m] above the ground
MAST_M = (30.0, 80.0)
#: spacing of a task's waypoints along its span [m]
WAYPOINT_SPACING_M = (100.0, 220.0)
#: the side of a sub-box of the Jacksboro DEM [m] (its ENU extent is about 10.6 x 9.8 km)
JACKSBORO_SIDE_M = (2200.0, 3200.0)
#: the Jacksboro DEM's ENU extent about its sample origin that sub-boxes are drawn from [m]
JACKSBORO_EXTENT = Box(-4000.0, 4500.0, -3500.0, 4500.0)
#: the grid cell [m] the checks and plans use over each terrain (the sample DEM's cells are ~90 m)
CELL_M = {"builtin": 10.0, "sample:jacksboro": 30.0}


@dataclass(frozen=True)
class Family:
    """The ranges a family's scenarios are drawn from (each ``(lo, hi)`` inclusive)."""

    name: str
    description: str
    vehicles: tuple[int, int]
    tasks: tuple[int, int]
    waypoints: tuple[int, int]
    bases: tuple[int, int]
    steps: tuple[int, int]                 # N, the horizon in steps of dt_s
    horizon_slack: tuple[float, float]     # the horizon over the mission's lower bound
    t_delay_s: tuple[float, float]
    l_max_db: tuple[float, float]
    nofly_share: float = 0.3
    jacksboro_share: float = 0.5
    dt_s: float = 5.0
    v_max_mps: tuple[float, float] = (20.0, 30.0)
    v_min_mps: tuple[float, float] = (4.0, 8.0)
    buffer_mbit: tuple[float, float] = (50.0, 500.0)


FAMILIES: dict[str, Family] = {f.name: f for f in (
    Family("small", "2-3 UAVs, 3-6 tasks, N 24-40", vehicles=(2, 3), tasks=(3, 6), waypoints=(1, 4), bases=(1, 2),
           steps=(24, 40), horizon_slack=(1.2, 1.6), t_delay_s=(0.0, 60.0), l_max_db=(98.0, 104.0)),
    Family("four", "4 UAVs, 4-8 tasks, N 32-60", vehicles=(4, 4), tasks=(4, 8), waypoints=(1, 4), bases=(1, 2),
           steps=(32, 60), horizon_slack=(1.2, 1.6), t_delay_s=(0.0, 60.0), l_max_db=(98.0, 104.0)),
    Family("tight", "2-3 UAVs, 3-5 tasks: a horizon 1-3 steps above the mission bound, L_max 94-96 dB",
           vehicles=(2, 3), tasks=(3, 5), waypoints=(1, 3), bases=(1, 1), steps=(8, 40), horizon_slack=(1.0, 1.06),
           t_delay_s=(0.0, 15.0), l_max_db=(94.0, 96.0)),
)}


class GenerationError(DtnplanError, RuntimeError):
    """No draw of a seed passed the checks within :data:`MAX_ATTEMPTS` (names the family, seed and last failure)."""


@dataclass
class Generated:
    """A generated scenario: its file's data, where it was written, what the checks found, and how many draws it took."""

    name: str
    data: dict
    path: Path | None
    checks: dict
    attempts: int


class _Terrain:
    """One terrain's ground heights for placing positions (the checks ingest the DEM themselves)."""

    def __init__(self, dem: str, directory: Path):
        self.dem = dem
        self.path, self.frame = dem_and_frame(TerrainSource(dem=dem), directory)
        extent = BUILTIN_BOX if dem == "builtin" else JACKSBORO_EXTENT
        self.grid = load_terrain(self.path, self.frame, extent, CELL_M[dem])
        self.extent = extent

    def ground_m(self, x, y) -> np.ndarray:
        return np.asarray(self.grid.height_at(x, y), dtype=float)


def _r(value: float, digits: int = 1) -> float:
    return float(round(float(value), digits))


class _Draw:
    """One draw of a scenario from a family, in ENU over a terrain; ``data()`` writes its file's form."""

    def __init__(self, family: Family, rng: np.random.Generator, terrain: _Terrain, name: str):
        self.f, self.rng, self.terrain, self.name = family, rng, terrain, name
        self.box = self._box()

    def uniform(self, lo_hi) -> float:
        lo, hi = lo_hi
        return float(self.rng.uniform(lo, hi))

    def integer(self, lo_hi) -> int:
        lo, hi = lo_hi
        return int(self.rng.integers(lo, hi + 1))

    def _box(self) -> Box:
        if self.terrain.dem == "builtin":
            return self.terrain.extent
        e, side = self.terrain.extent, self.uniform(JACKSBORO_SIDE_M)
        x0 = self.uniform((e.x_min_m, e.x_max_m - side))
        y0 = self.uniform((e.y_min_m, e.y_max_m - side))
        return Box(x0, x0 + side, y0, y0 + side)

    def point(self, margin_m: float = EDGE_MARGIN_M) -> np.ndarray:
        b = self.box
        return np.array([self.uniform((b.x_min_m + margin_m, b.x_max_m - margin_m)),
                         self.uniform((b.y_min_m + margin_m, b.y_max_m - margin_m))])

    def inside(self, xy, margin_m: float = EDGE_MARGIN_M) -> bool:
        b = self.box
        return (b.x_min_m + margin_m <= xy[0] <= b.x_max_m - margin_m
                and b.y_min_m + margin_m <= xy[1] <= b.y_max_m - margin_m)

    def ground(self, xy) -> float:
        """The highest ground [m] within a waypoint tolerance's reach of ``xy`` (so a height above
        the ground holds over the whole waypoint cube)."""
        d = 15.0
        xs = xy[0] + np.array([0.0, -d, d, 0.0, 0.0])
        ys = xy[1] + np.array([0.0, 0.0, 0.0, -d, d])
        return float(self.terrain.ground_m(xs, ys).max())

    def span(self, count: int) -> list[np.ndarray]:
        """A task's waypoints: a straight span from a random point, at a random heading."""
        for _ in range(50):
            start, heading = self.point(), self.uniform((0.0, 2 * math.pi))
            step = self.uniform(WAYPOINT_SPACING_M)
            pts = [start + k * step * np.array([math.cos(heading), math.sin(heading)]) for k in range(count)]
            if all(self.inside(p) for p in pts):
                return pts
        return [self.point()]

    def draw(self) -> dict:
        f = self.f
        n_vehicles, n_tasks, n_bases = self.integer(f.vehicles), self.integer(f.tasks), self.integer(f.bases)
        start = self.point()
        start_ground = self.ground(start)
        vehicles = []
        for p in range(n_vehicles):
            v_max = _r(self.uniform(f.v_max_mps))
            vehicles.append({"name": f"uav{p + 1}", "xy": start, "agl_m": START_AGL_M + START_STACK_M * p,
                             "ground_m": start_ground, "v_min_mps": _r(min(self.uniform(f.v_min_mps), v_max)),
                             "v_max_mps": v_max, "buffer_mbit": _r(self.uniform(f.buffer_mbit), 0)})
        landing = start + self.rng.uniform(-300.0, 300.0, size=2)
        landing = landing if self.inside(landing) else start
        tasks = []
        for t in range(n_tasks):
            agl = self.uniform(TASK_AGL_M)
            pts = self.span(self.integer(f.waypoints))
            tasks.append({"name": f"T{t + 1}", "points": [(p, agl, self.ground(p)) for p in pts]})
        bases = []
        for b in range(n_bases):
            # the first base near the start area, as a ground station by the take-off site; others anywhere
            xy = start + self.rng.uniform(-600.0, 600.0, size=2) if b == 0 else self.point()
            xy = xy if self.inside(xy) else self.point()
            bases.append({"name": f"base{b + 1}" if n_bases > 1 else "base", "xy": xy,
                          "agl_m": self.uniform(MAST_M), "ground_m": float(self.terrain.ground_m(xy[0], xy[1]))})
        keep_clear = [start, landing] + [p for t in tasks for p, _, _ in t["points"]] + [b["xy"] for b in bases]
        nofly = self._nofly(keep_clear) if self.rng.uniform() < f.nofly_share else None
        l_max = _r(self.uniform(f.l_max_db))
        reach = free_space_range_m(l_max, 2400.0)
        return {"vehicles": vehicles, "landing": (landing, START_AGL_M, self.ground(landing)), "tasks": tasks,
                "bases": bases, "nofly": nofly, "t_delay_s": f.dt_s * self.integer((int(f.t_delay_s[0] / f.dt_s),
                                                                                     int(f.t_delay_s[1] / f.dt_s))),
                "l_max_db": l_max, "r_con_initial_m": _r(min(750.0, 0.95 * reach), 0),
                "slack": self.uniform(f.horizon_slack)}

    def _nofly(self, keep_clear) -> list[np.ndarray] | None:
        """A convex polygon (a jittered hexagon, counter-clockwise) clear of every given point by 100 m."""
        for _ in range(30):
            centre, radius = self.point(300.0), self.uniform((100.0, 200.0))
            angles = np.sort(self.rng.uniform(0, 2 * math.pi, size=6))
            if np.max(np.diff(np.r_[angles, angles[0] + 2 * math.pi])) > 2.0:
                continue  # too lopsided: keep its vertices spread
            poly = [centre + radius * np.array([math.cos(a), math.sin(a)]) for a in angles]
            if all(math.dist(centre, p) > radius + 100.0 for p in keep_clear):
                return poly
        return None


def _enu_data(draw: dict, box: Box) -> dict:
    def at(xy, agl, ground):
        return [_r(xy[0]), _r(xy[1]), _r(ground + agl)]

    lz = draw["landing"]
    heights = [ground + agl for t in draw["tasks"] for _, agl, ground in t["points"]]
    heights += [v["ground_m"] + v["agl_m"] for v in draw["vehicles"]] + [b["ground_m"] + b["agl_m"] for b in draw["bases"]]
    data = {
        "limits": {"x_min_m": _r(box.x_min_m), "x_max_m": _r(box.x_max_m), "y_min_m": _r(box.y_min_m),
                   "y_max_m": _r(box.y_max_m), "z_min_m": 0.0, "z_max_m": _r(max(heights) + 200.0)},
        "landing_m": at(*lz),
        "vehicles": [{"name": v["name"], "initial_position_m": at(v["xy"], v["agl_m"], v["ground_m"]),
                      **{k: v[k] for k in ("v_min_mps", "v_max_mps", "buffer_mbit")}} for v in draw["vehicles"]],
        "base_stations": [{"name": b["name"], "position_m": at(b["xy"], b["agl_m"], b["ground_m"])}
                          for b in draw["bases"]],
        "tasks": [{"name": t["name"], "waypoints_m": [at(*p) for p in t["points"]]} for t in draw["tasks"]],
    }
    if draw["nofly"] is not None:
        data["no_fly_zones"] = [{"name": "nofly", "polygon_m": [[_r(x), _r(y)] for x, y in draw["nofly"]]}]
    return data


def _geographic_data(draw: dict, terrain: _Terrain, box: Box) -> dict:
    frame = terrain.frame

    def latlon(xy) -> dict:
        lat, lon, _ = frame.enu_to_geodetic(float(xy[0]), float(xy[1]), 0.0)
        return {"lat_deg": _r(lat, 6), "lon_deg": _r(lon, 6)}

    def at(xy, agl, _ground=None) -> dict:
        return {**latlon(xy), "alt_agl_m": _r(agl)}

    corners = [latlon((x, y)) for x in (box.x_min_m, box.x_max_m) for y in (box.y_min_m, box.y_max_m)]
    ground = terrain.ground_m(*np.meshgrid(np.linspace(box.x_min_m, box.x_max_m, 40),
                                           np.linspace(box.y_min_m, box.y_max_m, 40)))
    top = max([b["ground_m"] + b["agl_m"] for b in draw["bases"]]
              + [float(ground.max()) + TASK_AGL_M[1], draw["vehicles"][-1]["ground_m"] + draw["vehicles"][-1]["agl_m"]])
    data = {
        "terrain": {"dem": terrain.dem, "origin_lat_deg": frame.lat_deg, "origin_lon_deg": frame.lon_deg,
                    "origin_h_m": frame.h_m},
        # a lat/lon box a little outside the ENU sub-box: its inscribed ENU rectangle then holds the sub-box
        "limits": {"south_deg": _r(min(c["lat_deg"] for c in corners) - 2e-5, 6),
                   "north_deg": _r(max(c["lat_deg"] for c in corners) + 2e-5, 6),
                   "west_deg": _r(min(c["lon_deg"] for c in corners) - 2e-5, 6),
                   "east_deg": _r(max(c["lon_deg"] for c in corners) + 2e-5, 6),
                   "alt_min_amsl_m": _r(float(ground.min()) - 50.0), "alt_max_amsl_m": _r(top + 200.0)},
        "landing": at(*draw["landing"]),
        "vehicles": [{"name": v["name"], "initial_position": at(v["xy"], v["agl_m"]),
                      **{k: v[k] for k in ("v_min_mps", "v_max_mps", "buffer_mbit")}} for v in draw["vehicles"]],
        "base_stations": [{"name": b["name"], "position": at(b["xy"], b["agl_m"])} for b in draw["bases"]],
        "tasks": [{"name": t["name"], "waypoints": [at(p, agl) for p, agl, _ in t["points"]]} for t in draw["tasks"]],
    }
    if draw["nofly"] is not None:
        data["no_fly_zones"] = [{"name": "nofly", "polygon": [latlon(p) for p in draw["nofly"]]}]
    return data


def scenario_data(family: Family, draw: dict, terrain: _Terrain, box: Box, name: str, n_steps: int,
                  seed: int, attempt: int) -> dict:
    """A draw as a scenario file's data (ENU form over the built-in terrain, geographic over a DEM)."""
    positions = (_enu_data(draw, box) if terrain.dem == "builtin"
                 else _geographic_data(draw, terrain, box))
    return {
        "name": name,
        "description": f"generated: family {family.name!r} ({family.description}), seed {seed}, draw {attempt}, "
                       f"over {terrain.dem}",
        "horizon_s": n_steps * family.dt_s, "dt_s": family.dt_s, "terrain_clearance_m": 100.0,
        **positions,
        "communication": {"t_delay_s": draw["t_delay_s"], "l_max_db": draw["l_max_db"],
                          "r_con_initial_m": draw["r_con_initial_m"], "tightening": "itm"},
        "tin": {"max_triangles": "auto", "cell_m": CELL_M[terrain.dem]},
        "solver": {"time_limit_s": 120.0},
    }


def _write(data: dict, path: Path) -> Path:
    with atomic_path(path, suffix=".toml") as tmp:
        Path(tmp).write_bytes(tomli_w.dumps(data).encode())
    return path


def _horizon_steps(family: Family, draft_path: Path, dem_directory: Path, slack: float) -> int | None:
    """N from the mission's lower bound times ``slack``, within the family's range (None: out of range)."""
    scenario = load_scenario(draft_path, dem_directory=dem_directory)
    dem, frame = dem_and_frame(scenario.terrain, dem_directory)
    _, tin = scenario_terrain(scenario, dem, frame)
    data = PlannerData(scenario, tin)
    if not bounds_hold(data):
        return None
    eta = mission_lower_bound(data).eta_steps
    lo, hi = family.steps
    n = max(lo, math.ceil(eta * slack + 1e-9), eta + 1)
    return n if n <= hi else None


def generate(family: str | Family, seed: int, directory: str | Path, *, dem_directory: str | Path,
             terrain: str | None = None, max_attempts: int = MAX_ATTEMPTS) -> Generated:
    """Seed ``seed`` of ``family`` as a checked scenario file ``<family>-<seed>.toml`` in ``directory``.

    ``terrain`` ("builtin" or "sample:jacksboro") overrides the family's draw of it. Raises
    :class:`GenerationError` where no draw passes the checks in ``max_attempts``."""
    if isinstance(family, str) and family not in FAMILIES:
        raise GenerationError(f"unknown family {family!r}; known: {', '.join(FAMILIES)}")
    if terrain is not None and terrain not in CELL_M:
        raise GenerationError(f"unknown terrain {terrain!r} for generated scenarios; known: {', '.join(CELL_M)}")
    fam = FAMILIES[family] if isinstance(family, str) else family
    directory, dem_directory = Path(directory), Path(dem_directory)
    directory.mkdir(parents=True, exist_ok=True)
    dem_directory.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng((list(FAMILIES).index(fam.name) if fam.name in FAMILIES else 99, seed))
    name = f"{fam.name}-{seed:03d}"
    path = directory / f"{name}.toml"
    terrains: dict[str, _Terrain] = {}
    last = "no draw"
    for attempt in range(1, max_attempts + 1):
        dem = terrain or ("sample:jacksboro" if rng.uniform() < fam.jacksboro_share else "builtin")
        if dem not in terrains:
            terrains[dem] = _Terrain(dem, dem_directory)
        drawer = _Draw(fam, rng, terrains[dem], name)
        draw = drawer.draw()
        draft = directory / f".{name}.draft.toml"
        try:
            _write(scenario_data(fam, draw, terrains[dem], drawer.box, name, fam.steps[1], seed, attempt), draft)
            n_steps = _horizon_steps(fam, draft, dem_directory, draw["slack"])
            if n_steps is None:
                last = f"draw {attempt}: its mission bound does not fit N <= {fam.steps[1]}"
                continue
            data = scenario_data(fam, draw, terrains[dem], drawer.box, name, n_steps, seed, attempt)
            _write(data, draft)
            checks = check_scenario(load_scenario(draft, dem_directory=dem_directory), dem_directory)
        except DtnplanError as exc:
            last = f"draw {attempt}: {exc}"
            continue
        draft.replace(path)
        return Generated(name, data, path, checks, attempt)
    (directory / f".{name}.draft.toml").unlink(missing_ok=True)
    raise GenerationError(f"family {fam.name!r}, seed {seed}: no draw of {max_attempts} passed the checks; "
                          f"the last: {last}")


__all__ = ["FAMILIES", "Family", "GenerationError", "Generated", "generate"]

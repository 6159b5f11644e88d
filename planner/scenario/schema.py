"""Scenarios as validated data: vehicles, base stations, tasks, limits, radio and solver options.

Read from TOML or YAML files (``scenarios/paper-s0.toml`` ...) by planner.scenario.files, positions
given in geographic form converted first (planner.scenario.geographic). Every error names the file, the field
and the value. Units are in the field names; times are seconds and are converted to steps of ``dt_s``.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from propagation.itm.attenuation import free_space_loss_db
from propagation.radio import RadioParameters
from terrain.builtin import RELIEFS, relief_named
from terrain.errors import DtnplanError

Vec3 = tuple[float, float, float]


class ScenarioError(DtnplanError, ValueError):
    """A scenario that cannot be used; names the file, the field and the value."""

    def __init__(self, message: str, *, path: str | Path | None = None, field: str | None = None, value=None):
        self.message = message
        self.path = None if path is None else str(path)
        self.field = field
        self.value = value
        where = ": ".join(p for p in (self.path, field) if p)
        super().__init__(f"{where}: {message}" if where else message)


@contextmanager
def in_file(path: str | Path):
    """ScenarioErrors raised inside name ``path`` as their file where they name none (the checks over
    the terrain see a Scenario, not the file it came from)."""
    try:
        yield
    except ScenarioError as exc:
        if exc.path is not None:
            raise
        raise ScenarioError(exc.message, path=path, field=exc.field, value=exc.value) from None


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True, allow_inf_nan=False)


class Vehicle(_Strict):
    """A UAV: its initial state, speed limits [m/s], buffer [Mbit] and acceleration weights r_p (7)."""

    name: str
    """unique among vehicles, base stations and tasks"""
    initial_position_m: Vec3
    """the start (step 0)"""
    v_min_mps: float = Field(6.0, ge=0)
    """least speed (2)-(6)"""
    v_max_mps: float = Field(28.0, gt=0)
    """greatest speed (2)-(6)"""
    buffer_mbit: float = Field(100.0, ge=0)
    """on-board storage B_p (50)"""
    acceleration_weights: Vec3 = (0.1, 0.1, 0.2)
    """r_p per axis in J_acc (7)"""

    @model_validator(mode="after")
    def _speeds(self):
        if self.v_min_mps > self.v_max_mps:
            raise ValueError(f"v_min_mps {self.v_min_mps} exceeds v_max_mps {self.v_max_mps}")
        if any(w < 0 for w in self.acceleration_weights):
            raise ValueError(f"acceleration_weights {self.acceleration_weights} must be nonnegative")
        return self


class BaseStation(_Strict):
    name: str = "base"
    """unique among vehicles, base stations and tasks"""
    position_m: Vec3
    """the station's antenna: a data sink"""


class Task(_Strict):
    """A task: its ordered waypoints (ENU [m]); served by one vehicle, sensing from first to last."""

    name: str
    """unique among vehicles, base stations and tasks"""
    waypoints_m: list[Vec3] = Field(min_length=1)
    """ordered waypoints, sensed from first to last by one vehicle"""


class Limits(_Strict):
    """The flight box (10)-(12) [m]."""

    x_min_m: float
    """the flight box (10)-(12): west edge"""
    x_max_m: float
    """east edge"""
    y_min_m: float
    """south edge"""
    y_max_m: float
    """north edge"""
    z_min_m: float
    """lowest height"""
    z_max_m: float
    """highest height"""

    @model_validator(mode="after")
    def _ordered(self):
        for axis in "xyz":
            lo, hi = getattr(self, f"{axis}_min_m"), getattr(self, f"{axis}_max_m")
            if not lo < hi:
                raise ValueError(f"{axis}_min_m {lo} must be below {axis}_max_m {hi}")
        return self

    def contains(self, p: Vec3, margin_m: float = 0.0) -> bool:
        return (self.x_min_m - margin_m <= p[0] <= self.x_max_m + margin_m
                and self.y_min_m - margin_m <= p[1] <= self.y_max_m + margin_m
                and self.z_min_m - margin_m <= p[2] <= self.z_max_m + margin_m)


class NoFlyZone(_Strict):
    """A vertical prism over a convex polygon (counter-clockwise x, y [m]) between two heights [m]."""

    name: str
    """the zone's name"""
    polygon_m: list[tuple[float, float]] = Field(min_length=3)
    """a convex polygon (counter-clockwise x, y), at least 3 vertices"""
    z_min_m: float = -1e4
    """the prism's lowest height"""
    z_max_m: float = 1e4
    """the prism's highest height"""


class Communication(_Strict):
    """Data gathering and the delay-tolerant network (Sections 3.9-3.11)."""

    sensing_rate_mbps: float = Field(2.0, gt=0)
    """data rate while sensing (43)-(45)"""
    c_max_mbps: float = Field(4.0, gt=0)
    """link capacity (46)"""
    c_max_out_mbps: float = Field(4.0, gt=0)
    """capacity out of a node (47)"""
    c_max_in_mbps: float = Field(4.0, gt=0)
    """capacity into a node (48)"""
    t_delay_s: float = Field(0.0, ge=0)
    """longest a message may stay on board before it reaches a base (52)"""
    d_con: int = Field(8, ge=4)
    """connectivity polytope's discretisation (57), even"""
    r_con_initial_m: float = Field(750.0, gt=0)
    """connectivity radius R_con at the start of the radio loop"""
    r_con_step_m: float = Field(150.0, gt=0)
    """the paper's tightening step (Section 4.1)"""
    #: how R_con shrinks at a violated link: "paper" by r_con_step_m (Section 4.1), "itm" to the
    #: distance along the link at which its ITM loss meets L_max (planner.loop.tightening.tighten_r_con)
    tightening: Literal["paper", "itm"] = "paper"
    """"paper" (by r_con_step_m) or "itm" (to where the link meets L_max)"""
    l_max_db: float = Field(98.0, gt=0, le=300)
    """path-loss limit L_max of a data-carrying link (at most 300 dB: free space alone reaches it beyond the Moon at 2.4 GHz)"""
    paper_polytope: bool = False
    """R_con exactly as given, as the paper does: (57)'s polytope then allows links up to its corner factor
    longer than R_con (8 % for d_con = 8), past the distance where free space alone exceeds L_max. By
    default R_con is held within that distance divided by the corner factor"""

    @field_validator("d_con")
    @classmethod
    def _even(cls, v):
        if v % 2:
            raise ValueError(f"d_con {v} must be even")
        return v


def names_a_made_dem(dem: str) -> bool:
    """Whether a ``terrain.dem`` value names a DEM dtnplan makes itself (a built-in terrain of
    terrain.builtin.RELIEFS, or a sample), not a file."""
    return dem in RELIEFS or dem.startswith(("sample:", "builtin:"))


class TerrainSource(_Strict):
    """The DEM a scenario is planned over and the geodetic origin of its ENU frame.

    ``dem`` is "builtin" (the seeded synthetic terrain, version 3), "builtin:v2" (its version 2),
    "builtin:headland" (version 2 with the base station's headland a plateau; terrain.builtin.RELIEFS),
    "sample:jacksboro" (the real DEM matplotlib ships, terrain.samples) or a DEM file (a path relative
    to the scenario file, or absolute). The origin defaults to the built-in one for the built-in
    terrains and to the sample's for "sample:jacksboro"; a file needs it. ``dtnplan --terrain/--origin``
    override both.
    """

    dem: str = "builtin"
    """"builtin" (version 3), "builtin:v2", "builtin:headland", "sample:jacksboro" or a DEM file (relative to the scenario file)"""
    origin_lat_deg: float | None = Field(None, ge=-90, le=90)
    """the ENU origin's latitude (a DEM file needs it; else per DEM)"""
    origin_lon_deg: float | None = Field(None, ge=-180, le=180)
    """the ENU origin's longitude"""
    origin_h_m: float = 0.0
    """the ENU origin's height in the DEM's datum"""

    @model_validator(mode="after")
    def _origin(self):
        if (self.origin_lat_deg is None) != (self.origin_lon_deg is None):
            raise ValueError("give both origin_lat_deg and origin_lon_deg, or neither")
        if not names_a_made_dem(self.dem) and self.origin_lat_deg is None:
            raise ValueError(f"the DEM file {self.dem!r} needs origin_lat_deg and origin_lon_deg")
        if self.dem.startswith("sample:") and self.dem != "sample:jacksboro":
            raise ValueError(f"unknown sample DEM {self.dem!r}; known: sample:jacksboro")
        if self.dem.startswith("builtin:"):
            relief_named(self.dem)  # ValueError naming the known ones
        return self


class TinOptions(_Strict):
    """The TIN of eqs. (17)-(24): its triangle budget (at least 2, or "auto": the smallest of
    planner.scenario.tin_budget.TIN_BUDGETS that every start, waypoint and landing clears, and beyond
    them a halved error target until every point clears, down to ``max_error_m``), its error target
    [m] and the ENU grid's cell [m]."""

    max_triangles: int | Literal["auto"] = 32
    """the TIN's triangle budget (>= 2), or "auto" (as many as every point needs to clear the TIN: the relief decides)"""
    max_error_m: float = Field(1.0, gt=0)
    """the TIN's error target"""
    cell_m: float = Field(10.0, gt=0)
    """the ENU grid's cell"""
    focus_m: float | None = Field(None, gt=0)
    """half-width of the corridor around the mission's ways (its lines, and from every start, task end and landing to every task end) where the TIN follows the DEM; elsewhere it may lie higher (fewer triangles; None: the whole box)"""
    between_steps: bool = False
    """keep the clearance along the straight way between sample times too, not only at them: the TIN is fitted to the DEM's highest point within one step's flight (a narrow ridge cannot hide between two samples; the TIN lies higher on slopes)"""
    max_above_m: float | None = Field(None, gt=0)
    """with "auto": go on halving the error target until the TIN lies at most this far above the DEM in the focus (or the whole box)"""

    @field_validator("max_triangles")
    @classmethod
    def _budget(cls, v):
        if v != "auto" and v < 2:
            raise ValueError(f"max_triangles {v} must be at least 2 (the box's two triangles), or \"auto\"")
        return v


class SolverOptions(_Strict):
    """The solve: time limit [s], relative gap, threads, seed, ``deterministic``, and ``max_binaries``, the largest model
    (estimated binaries, planner.model.build.estimated_binaries) that is built at all: a larger one is
    refused at once, naming its size (raise the limit to build it anyway)."""

    time_limit_s: float = Field(120.0, gt=0)
    """every phase of a solve fits in it"""
    mip_gap: float = Field(0.01, ge=0)
    """relative gap to stop at"""
    threads: int = Field(1, ge=1)
    """HiGHS threads"""
    seed: int = 0
    """HiGHS random seed"""
    max_binaries: int = Field(200_000, gt=0)
    """the largest model (estimated binaries) built at all"""
    #: count every time limit in work, not wall seconds (planner.model.clock), on one thread: a re-solve of
    #: the same inputs gives the same plan (``dtnplan audit --resolve`` checks it). Unset: the ``dtnplan``
    #: commands count work (their ``--wall-clock`` opts out), a library call (planner.plan_once) wall seconds
    deterministic: bool | None = None
    """count the time limit in work, not wall seconds, on one thread: reproducible plans (unset: the commands do)"""

    def counts_work(self, requested: bool | None = None, default: bool = True) -> bool:
        """Whether a solve counts work (deterministic mode): ``requested`` (a command's --deterministic or
        --wall-clock) where given, else this table's ``deterministic``, else ``default`` (the commands': True)."""
        if requested is not None:
            return bool(requested)
        return default if self.deterministic is None else bool(self.deterministic)


class Scenario(_Strict):
    """A planning problem: Section 3 of the paper, with the parameters of its Tables 1-4."""

    name: str
    """the scenario's name"""
    description: str = ""
    """one line for listings"""
    vehicles: list[Vehicle] = Field(min_length=1)
    """the UAVs ([[vehicles]])"""
    base_stations: list[BaseStation] = Field(default_factory=list)
    """the data sinks ([[base_stations]]; communication needs one)"""
    tasks: list[Task] = Field(default_factory=list)
    """the tasks ([[tasks]])"""
    landing_m: Vec3
    """the landing waypoint every vehicle ends at (32)"""
    limits: Limits
    """the flight box ([limits])"""
    horizon_s: float = Field(160.0, gt=0)
    """planning horizon T; a whole number of dt_s (N = T / dt steps)"""
    dt_s: float = Field(5.0, gt=0)
    """sample time"""
    safety_distance_m: Vec3 = (50.0, 50.0, 50.0)
    """anti-collision box per axis (13)-(16)"""
    waypoint_tolerance_m: float = Field(10.0, gt=0)
    """half side of a waypoint's cube (25)-(30)"""
    terrain_clearance_m: float = Field(100.0, ge=0)
    """d_TIN above the TIN (24)"""
    t_separation_s: float = Field(5.0, ge=0)
    """landing separation (40)"""
    landing_order: Literal["any", "fixed"] = "any"
    """"any" (free order) or "fixed" (the paper's, by vehicle order)"""
    d_vel: int = Field(8, ge=4)
    """speed polytope's discretisation (even, >= 4) (2)"""
    alpha_vel: float = Field(1.05, ge=1.0)
    """speed polytope's scaling of V_min (3)-(5)"""
    gamma_finish: float = Field(100.0, gt=0)
    """weight of the mission time in the objective (58)-(60)"""
    communication: Communication | None = None
    """Sections 3.9-3.11; without it no data constraints (Scenario 0)"""
    radio: RadioParameters = RadioParameters()
    """the link analysis's radio (Table 4)"""
    tin: TinOptions = TinOptions()
    """the TIN of (17)-(24)"""
    solver: SolverOptions = SolverOptions()
    """the solve's options"""
    terrain: TerrainSource = TerrainSource()
    """the DEM planned over and the ENU origin"""
    no_fly_zones: list[NoFlyZone] = Field(default_factory=list)
    """vertical prisms no vehicle may enter ([[no_fly_zones]])"""
    #: the record of positions given in geographic form (planner.scenario.geographic): the frame and DEM they
    #: were converted with and each field's entry as written; empty for an ENU scenario
    geographic: dict = Field(default_factory=dict)
    """written by the loader: the record of positions given in geographic form (never in a file)"""

    # derived, in steps
    @property
    def n_steps(self) -> int:
        return int(round(self.horizon_s / self.dt_s))

    @property
    def t_separation_steps(self) -> int:
        return int(math.ceil(self.t_separation_s / self.dt_s - 1e-9))

    @property
    def t_delay_steps(self) -> int:
        return int(math.floor(self.communication.t_delay_s / self.dt_s + 1e-9)) if self.communication else 0

    @property
    def node_names(self) -> list[str]:
        return [v.name for v in self.vehicles] + [b.name for b in self.base_stations]

    @model_validator(mode="after")
    def _consistent(self):
        if abs(self.horizon_s / self.dt_s - round(self.horizon_s / self.dt_s)) > 1e-9:
            raise ValueError(f"horizon_s {self.horizon_s} is not a whole number of steps of dt_s {self.dt_s}")
        if self.d_vel % 2:
            raise ValueError(f"d_vel {self.d_vel} must be even")
        names = self.node_names + [t.name for t in self.tasks]
        if len(set(names)) != len(names):
            raise ValueError(f"vehicle, base station and task names must be unique, got {names}")
        if self.communication is not None and not self.base_stations:
            raise ValueError("a scenario with communication needs at least one base station")
        return self


def _field_path(loc) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _lookup(data, loc):
    for part in loc:
        try:
            data = data[part]
        except (KeyError, IndexError, TypeError):
            return None
    return data


def check_semantics(s: Scenario, path=None) -> None:
    """Checks that span fields: waypoints inside the box, reachability of the landing site."""
    def fail(field, value, message):
        raise ScenarioError(message, path=path, field=field, value=value)

    for t, task in enumerate(s.tasks):
        for w, wp in enumerate(task.waypoints_m):
            if not s.limits.contains(wp):
                fail(f"tasks[{t}].waypoints_m[{w}]", wp, f"waypoint {wp} of task {task.name!r} lies outside the box")
    if not s.limits.contains(s.landing_m):
        fail("landing_m", s.landing_m, f"landing waypoint {s.landing_m} lies outside the box")
    for v, veh in enumerate(s.vehicles):
        if not s.limits.contains(veh.initial_position_m):
            fail(f"vehicles[{v}].initial_position_m", veh.initial_position_m,
                 f"initial position {veh.initial_position_m} of {veh.name!r} lies outside the box")
        need_s = math.dist(veh.initial_position_m, s.landing_m) / veh.v_max_mps
        if need_s > s.horizon_s:
            fail("horizon_s", s.horizon_s, f"horizon {s.horizon_s} s is too short: {veh.name!r} needs {need_s:.0f} s "
                                            f"at v_max to reach the landing site")
    for b, base in enumerate(s.base_stations):
        if not all(math.isfinite(c) for c in base.position_m):
            fail(f"base_stations[{b}].position_m", base.position_m, "position must be finite")
    if s.communication is not None:
        reach_m = free_space_range_m(s.communication.l_max_db, s.radio.f_mhz)
        closest_m = min(s.safety_distance_m)
        if reach_m < closest_m:
            fail("communication.l_max_db", s.communication.l_max_db,
                 f"L_max {s.communication.l_max_db:g} dB is exceeded by the free-space loss alone beyond "
                 f"{reach_m:.3g} m at {s.radio.f_mhz:g} MHz (the link analysis takes max(ITM, free space)), "
                 f"so no link longer than that can meet it; vehicles keep {closest_m:g} m apart "
                 f"(safety_distance_m). Raise l_max_db: a link of r_con_initial_m = "
                 f"{s.communication.r_con_initial_m:g} m needs at least "
                 f"{float(free_space_loss_db(s.communication.r_con_initial_m, s.radio.f_mhz)):.1f} dB")


def free_space_range_m(l_max_db: float, f_mhz: float) -> float:
    """The distance [m] at which the free-space loss (propagation.itm.free_space_loss_db: 32.45 +
    20 log10(f MHz) + 20 log10(d km)) reaches l_max_db [dB] at f_mhz [MHz]."""
    return 1000.0 * 10.0 ** ((l_max_db - 32.45 - 20.0 * math.log10(f_mhz)) / 20.0)


def validated(model: type[BaseModel], raw, field: str, path=None):
    """``raw`` validated as ``model``, a ScenarioError naming the file and ``field`` (with the failing
    part's location) otherwise."""
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join([field, *(str(p) for p in err["loc"])])
        raise ScenarioError(f"{err['msg']} (value {raw!r})", path=path, field=where, value=raw) from None


def parse_scenario(data: dict, path=None) -> Scenario:
    """Validate a scenario given as a mapping (as read from a file)."""
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = tuple(err["loc"])
        value = _lookup(data, loc)
        raise ScenarioError(f"{err['msg']} (value {value!r})", path=path, field=_field_path(loc) or None,
                            value=value) from None
    check_semantics(scenario, path)
    return scenario

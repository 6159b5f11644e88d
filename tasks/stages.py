"""The pipeline's stages as Prefect tasks: thin wrappers that read stored inputs, call the library
and store their outputs. No planning logic lives here.

Each task's cache key is its inputs' contents, its parameters and the code version
(:mod:`tasks.caching`); the flow attaches the cache policy and result storage at run time.
"""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pandas as pd
from prefect import task
from prefect.cache_policies import NO_CACHE

from planner import PlannerData, SolveOptions, StrategyOptions, build_model, plan_once, write_mps
from planner.model.build import check_buildable, estimated_binaries
from planner.strategy.corridor import applies as corridor_applies
from planner.strategy.corridor import growing_components
from planner.loop.plan_links import analyse_plan, tighten_plan_links
from planner.model import progress
from planner.loop.shadows import coverage_maps
from planner.model.diagnose import diagnose_infeasibility, explain
from planner.model.link_shadows import LinkShadow
from planner.model.solution import Plan
from planner.reporting.tables import IterationOutputs, write_reports
from planner.scenario.schema import Scenario
from propagation.coverage import CoverageMap
from terrain import EnuFrame, build_tin, load_terrain, read_grid_geotiff, write_grid_geotiff
from terrain.focus import focus_mask
from terrain.frame import Box
from terrain.tin_io import load_tin, save_tin

from .store import ArtifactRef, commit, scratch, store_bytes

PLAN_TABLES = ("trajectory", "visits", "flows", "buffers", "links")


# ---- (de)serialisation of the stored artefacts ------------------------------------------------
#: the date of every member of a stored plan's zip: the same plan gives the same bytes (and hash)
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def save_plan(plan: Plan) -> ArtifactRef:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        def member(name: str, data) -> None:
            zf.writestr(zipfile.ZipInfo(name, date_time=ZIP_DATE), data, compress_type=zipfile.ZIP_DEFLATED)
        for name in PLAN_TABLES:
            member(f"{name}.parquet", getattr(plan, name).to_parquet(index=False))
        member("meta.json", json.dumps({"mission_steps": plan.mission_steps, "objective": plan.objective}))
    return store_bytes(buf.getvalue(), ".zip", "plan")


def load_plan(ref: ArtifactRef) -> Plan:
    with zipfile.ZipFile(ref.path) as zf:
        tables = {name: pd.read_parquet(io.BytesIO(zf.read(f"{name}.parquet"))) for name in PLAN_TABLES}
        meta = json.loads(zf.read("meta.json"))
    return Plan(**tables, mission_steps=meta["mission_steps"], objective=meta["objective"])


def save_array(array: np.ndarray, kind: str) -> ArtifactRef:
    buf = io.BytesIO()
    np.save(buf, array)
    return store_bytes(buf.getvalue(), ".npy", kind)


def load_array(ref: ArtifactRef) -> np.ndarray:
    return np.load(ref.path)


def save_table(df: pd.DataFrame, kind: str) -> ArtifactRef:
    return store_bytes(df.to_parquet(index=False), ".parquet", kind)


def scenario_of(scenario_json: str) -> Scenario:
    return Scenario.model_validate_json(scenario_json)


def save_shadows(shadows) -> ArtifactRef:
    """The link shadows (planner.model.link_shadows) as a JSON list, in the order found."""
    return store_bytes(json.dumps([z.model_dump(mode="json") for z in shadows], sort_keys=True).encode(), ".json",
                       "link-shadows")


def load_shadows(ref: ArtifactRef | None) -> tuple:
    if ref is None:
        return ()
    return tuple(LinkShadow.model_validate(z) for z in json.loads(open(ref.path).read()))


def violated_links(links: ArtifactRef) -> int:
    """How many rows of a stored link table (analyse-links) exceed L_max while carrying data."""
    return int(pd.read_parquet(links.path).violated.sum())


def load_coverage(refs: dict | None) -> dict:
    return {} if not refs else {name: CoverageMap.load(ref.path) for name, ref in refs.items()}


# ---- the solve's progress as the Prefect task's ---------------------------------------------
#: seconds between two updates of a task's progress artefact (the console keeps every line)
PROGRESS_EVERY_S = 10.0


def task_progress():
    """A progress listener (planner.model.progress) that keeps the running Prefect task's progress
    artefact at the solve's share of its time limit, described by its latest line (at most every
    :data:`PROGRESS_EVERY_S`); outside a task run (a stage's body called directly) it does nothing."""
    from prefect.context import TaskRunContext

    context = TaskRunContext.get()
    if context is None:
        return lambda line, elapsed_s, total_s: None
    from prefect.artifacts import create_progress_artifact, update_progress_artifact

    state = {"id": None, "last": -1e9}

    def listener(line: str, elapsed_s: float, total_s: float) -> None:
        if elapsed_s - state["last"] < PROGRESS_EVERY_S and state["id"] is not None:
            return
        state["last"] = elapsed_s
        share = 100.0 * min(max(elapsed_s / total_s, 0.0), 1.0) if total_s > 0 else 0.0
        text = f"{elapsed_s:.0f} of {total_s:.0f} s: {line.strip()}"
        if state["id"] is None:
            state["id"] = create_progress_artifact(progress=share, description=text)
        else:
            update_progress_artifact(state["id"], progress=share, description=text)
    return listener


# ---- the stages ------------------------------------------------------------------------------
@task(name="ingest-dem", persist_result=True)
def ingest_dem(dem: ArtifactRef, frame: dict, box_m: tuple, cell_m: float, local_metric: bool = False) -> ArtifactRef:
    """DEM file -> the ENU terrain grid (a 2-band GeoTIFF) over the scenario's box."""
    grid = load_terrain(dem.path, EnuFrame(**frame), Box(*box_m), cell_m, local_metric=local_metric)
    with scratch(".tif") as tmp:
        write_grid_geotiff(grid, tmp)
    return commit(tmp, "terrain-grid")


@task(name="build-tin", persist_result=True)
def build_tin_stage(grid: ArtifactRef, max_error_m: float, max_triangles: int | None,
                    focus: dict | None = None, between_steps_m: float = 0.0) -> ArtifactRef:
    """ENU grid -> the conservative TIN of eqs. (17)-(24) (``max_triangles`` None: stop at the error alone;
    ``focus`` {"segments_m": [[x0, y0, x1, y1], ...], "radius_m": r}: follow the DEM only near those, terrain.focus;
    ``between_steps_m``: above the DEM's highest point within that distance, terrain.focus.dilated)."""
    enu = read_grid_geotiff(grid.path)
    mask = None if focus is None else focus_mask(enu, np.asarray(focus["segments_m"]), focus["radius_m"])
    tin = build_tin(enu, max_error_m, max_triangles, focus=mask, between_steps_m=between_steps_m)
    with scratch(".npz") as tmp:
        save_tin(tin, tmp)
    return commit(tmp, "tin")


@task(name="coverage-maps", persist_result=True)
def coverage_stage(scenario_json: str, grid: ArtifactRef) -> dict:
    """Each base station's coverage over the box (planner.loop.shadows.coverage_maps): base -> a stored map."""
    refs = {}
    for name, cov in coverage_maps(scenario_of(scenario_json), read_grid_geotiff(grid.path)).items():
        with scratch(".npz") as tmp:
            cov.save(tmp)
        refs[name] = commit(tmp, "coverage-map")
    return refs


@task(name="build-milp", persist_result=True)
def build_milp(scenario_json: str, tin: ArtifactRef, r_con: ArtifactRef | None, shadows: ArtifactRef | None = None,
               solver: dict | None = None) -> dict:
    """The MILP as an MPS file (for audit and for any other solver), and its size. Where the solve
    will not build it either (``solver``: the run's SolveOptions and strategy fields; the model too
    large to build within its time limit, planner.strategy.corridor), no MPS: ``mps`` None,
    ``corridors`` True and the estimated binaries and growing components in ``size``."""
    data = PlannerData(scenario_of(scenario_json), load_tin(tin.path),
                       r_con_m=None if r_con is None else load_array(r_con), link_shadows=load_shadows(shadows))
    if solver is not None:
        if corridor_applies(data, solver["time_limit_s"], StrategyOptions(**solver.get("strategy", {}))):
            check_buildable(data)  # the same errors as a build
            return {"mps": None, "corridors": True, "build_s": 0.0,
                    "size": {"binaries": estimated_binaries(data), "growing_components": growing_components(data)}}
    built = build_model(data)
    with scratch(".mps") as tmp:
        write_mps(built.model, tmp)
    return {"mps": commit(tmp, "model-mps"), "size": built.size(), "build_s": built.build_s, "corridors": False}


@task(name="solve-milp", persist_result=True)
def solve_milp(scenario_json: str, tin: ArtifactRef, grid: ArtifactRef, r_con: ArtifactRef | None,
               start: ArtifactRef | None, solver: dict, shadows: ArtifactRef | None = None) -> dict:
    """Load the inputs, plan once (planner.plan_once: from ``start``, the previous plan's variable
    values, where given), store the plan, its checker table and its values. ``solver`` holds
    SolveOptions' fields and, where a lever is changed, ``strategy``: StrategyOptions' fields."""
    options = dict(solver)
    strategy = options.pop("strategy", None)
    with progress.listening(task_progress()):
        result = plan_once(scenario_of(scenario_json), load_tin(tin.path),
                           r_con_m=None if r_con is None else load_array(r_con), grid=read_grid_geotiff(grid.path),
                           solve_options=SolveOptions(**options),
                           strategy=None if strategy is None else StrategyOptions(**strategy),
                           previous=None if start is None else json.loads(open(start.path).read()),
                           link_shadows=load_shadows(shadows))
    out = {"summary": {**result.solve.summary(), "start": result.started_from}, "trace": result.solve.trace,
           "size": None if result.built is None else result.built.size()}
    if result.plan is None:
        return {**out, "plan": None, "solution": None, "violations": None}
    solution = store_bytes(json.dumps(result.values(), sort_keys=True).encode(), ".json", "solution")
    return {**out, "plan": save_plan(result.plan), "solution": solution,
            "violations": save_table(result.violations, "violations"), "n_checker_violations": int(len(result.violations)),
            "mission_s": result.plan.mission_s}


@task(name="diagnose-milp", persist_result=True)
def diagnose_milp(scenario_json: str, tin: ArtifactRef, r_con: ArtifactRef | None, time_limit_s: float,
                  shadows: ArtifactRef | None = None, deterministic: bool = False) -> dict:
    """Which constraint group makes an infeasible model so, and the scenario's inputs behind it
    (planner.model.diagnose): the table's rows and the lines that explain them."""
    scenario = scenario_of(scenario_json)
    data = PlannerData(scenario, load_tin(tin.path), r_con_m=None if r_con is None else load_array(r_con),
                       link_shadows=load_shadows(shadows))
    table = diagnose_infeasibility(data, time_limit_s=time_limit_s, deterministic=deterministic)
    return {"table": json.loads(table.to_json(orient="records")), "causes": explain(table, scenario)}


@task(name="analyse-links", persist_result=True)
def analyse_plan_links(scenario_json: str, plan: ArtifactRef, grid: ArtifactRef, r_con: ArtifactRef) -> ArtifactRef:
    """ITM over the terrain for every ordered pair and step, merged with the plan's flows and R_con
    (planner.loop.plan_links.analyse_plan)."""
    table = analyse_plan(scenario_of(scenario_json), load_plan(plan), read_grid_geotiff(grid.path), load_array(r_con))
    return save_table(table, "links")


@task(name="tighten-rcon", persist_result=True)
def tighten_rcon(scenario_json: str, links: ArtifactRef, r_con: ArtifactRef, plan: ArtifactRef | None = None,
                 grid: ArtifactRef | None = None, coverage: dict | None = None,
                 shadows: ArtifactRef | None = None, earlier: list | None = None) -> dict:
    """Where a data-carrying link exceeds L_max (Section 4.1): a shadow of its base where the coverage
    map shows one, else R_con shrunk by the scenario's rule (planner.loop.plan_links.tighten_plan_links;
    ``earlier``: the earlier iterations' changes, for a violation that moved in time)."""
    new, changes, found = tighten_plan_links(scenario_of(scenario_json), pd.read_parquet(links.path), load_array(r_con),
                                             plan=None if plan is None else load_plan(plan),
                                             grid=None if grid is None else read_grid_geotiff(grid.path),
                                             coverage=load_coverage(coverage), shadows=load_shadows(shadows),
                                             earlier=earlier or ())
    return {"r_con": save_array(new, "r-con"), "changes": changes.to_dict("records"),
            "n_violated_links": violated_links(links),
            "shadows": save_shadows(found) if found else None}


@task(name="write-reports", cache_policy=NO_CACHE)  # cheap, and its outputs are the run folder's own
def write_run_reports(run_dir: str, scenario_json: str, results: list[dict], grid: ArtifactRef,
                      manifest: dict | None = None, coverage: dict | None = None) -> dict:
    """The run's tables, figures and, given the ``manifest``, report.html (planner.reporting.tables.write_reports)
    from every iteration's stored outputs: ``results`` holds per iteration its number, the solve
    stage's output, the link table and the R_con changes. Returns each report file's sha256."""
    iterations = []
    for r in results:
        solved = r["solved"]
        iterations.append(IterationOutputs(
            iteration=r["iteration"], summary=solved["summary"], trace=solved["trace"],
            plan=None if solved["plan"] is None else load_plan(solved["plan"]),
            links=None if r["links"] is None else pd.read_parquet(r["links"].path), changes=r["changes"],
            mission_s=solved.get("mission_s"), n_checker_violations=solved.get("n_checker_violations")))
    return write_reports(run_dir, scenario_of(scenario_json), read_grid_geotiff(grid.path), iterations, manifest,
                         coverage=load_coverage(coverage))

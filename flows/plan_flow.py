"""The ``plan`` flow: ingest -> TIN -> loop { build -> solve -> link analysis -> R_con tightening }.

:func:`plan_single_run` is the same run without Prefect and without the loop (``dtnplan plan``): one
solve, its links where the scenario has radios, the same run folder, so ``inspect``, ``export`` and
``audit`` read it as they read a run of the flow.

It only composes: each stage is a task of :mod:`tasks.stages`, the loop's stop rules are
:func:`planner.loop.stopping.loop_status`, the manifest is a :class:`planner.reporting.manifest.RunManifest`
and the reports are written by planner.reporting.tables. Each iteration starts from the previous iteration's
plan. Every iteration's inputs, parameters, code version and outputs (by sha256) go to the run's
``manifest.json``; the reports and figures go to ``artifacts/runs/<run_id>/``.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import shutil
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from prefect import flow
from prefect.artifacts import create_markdown_artifact, create_table_artifact

import terrain as terrain_lib
from planner import StrategyOptions, load_scenario
from planner.loop.stopping import kept_failing, kept_failing_text, loop_status, no_plan_status
from planner.model.data import initial_r_con_m
from planner.reporting.exports.contacts import node_numbers
from planner.reporting.exports.geo import heights_statement
from planner.reporting.manifest import (
    RunManifest,
    iteration_markdown,
    iteration_record,
    iteration_row,
    record_links,
    record_solve,
    versions,
    write_json,
)
from planner.scenario.checks import require_communication
from planner.scenario.terrain_setup import scenario_dem
from planner.scenario.tin_budget import scenario_tin
from planner.scenario.tin_focus import between_steps_m, mission_segments_m
from planner.strategy.no_plan import NoPlanFinding
from flows.errors import CommandError
from tasks.caching import code_version, sweep_partial_records
from tasks.settings import artifacts_root
from tasks.stages import (
    analyse_plan_links,
    build_milp,
    build_tin_stage,
    coverage_stage,
    diagnose_milp,
    ingest_dem,
    save_array,
    solve_milp,
    tighten_rcon,
    violated_links,
    write_run_reports,
)
from tasks.store import ArtifactRef, store_file, sweep_scratch
from terrain.errors import DiskFullError
from terrain.atomic import atomic_path
from terrain.tin_io import load_tin

from .pipeline import run_stage

#: seconds for each constraint group's feasibility solve when an infeasible model is diagnosed
DIAGNOSIS_UNIT_S = 10.0


def say(line: str) -> None:
    print(line, flush=True)


@dataclass
class _Run:
    """What every stage of one run reads: the scenario, its JSON, the run folder, the stored DEM and
    frame, the solver options and the manifest being written."""

    sc: object
    run_id: str
    run_dir: Path
    scenario_json: str
    dem_path: Path
    dem: ArtifactRef
    frame: dict
    solver: dict
    manifest: RunManifest
    prefect: bool = True  # False: each stage's body called directly (no cache, no Prefect artefacts)
    diagnose_s: float = DIAGNOSIS_UNIT_S  # seconds per constraint group of an infeasible iteration's diagnosis

    def say(self, line: str) -> None:
        if self.solver["progress"]:  # quiet (``plan --json``): stdout is the command's summary alone
            say(f"[{self.run_id}] {line}")

    def stage(self, stage, run_name: str, **kwargs):
        """(result, cache hit) of one stage: a cached Prefect task in the flow, else its body called; one
        console line for it (cached, or the seconds it took)."""
        t0 = time.perf_counter()
        if self.prefect:
            result, hit = run_stage(stage, run_name, **kwargs)
        else:
            result, hit = stage.fn(**kwargs), False
        self.say(f"stage {run_name}: {'cached' if hit else f'{time.perf_counter() - t0:.1f} s'}")
        return result, hit

    def artifact(self, create, **kwargs) -> None:
        """A Prefect artefact (``create``: create_markdown_artifact or create_table_artifact), in the flow only."""
        if self.prefect:
            create(**kwargs)


@flow(name="dtnplan-plan", log_prints=True)
def plan_flow(scenario: str = "paper-s2", terrain: str | None = None, origin: list[float] | None = None,
              local_metric: bool = False, max_iterations: int = 6, time_limit_s: float | None = None,
              deterministic: bool | None = None, run_id: str | None = None, strategy: dict | None = None,
              diagnose_s: float = DIAGNOSIS_UNIT_S) -> dict:
    """Plan a scenario (name or file) over a DEM (default: the built-in terrain); returns the summary.
    ``deterministic`` (or the scenario's ``solver.deterministic``) counts every time limit in work
    (planner.model.clock): the same inputs give the same plans, and ``dtnplan audit --resolve`` checks it.
    ``strategy``: fields of planner.strategy.options.StrategyOptions to change (a lever switched off,
    to measure it over the whole loop; benchmarks/convergence.py --vary start), recorded with the solver.
    ``diagnose_s``: seconds per constraint group when an iteration's model is infeasible (planner.model.diagnose)."""
    run_id = run_id or new_run_id()
    try:
        return _plan(scenario, terrain, origin, local_metric, max_iterations, time_limit_s, deterministic, run_id,
                     strategy, diagnose_s)
    except DiskFullError:
        _leave_nothing_partial(artifacts_root() / "runs" / run_id)
        raise


def _leave_nothing_partial(run_dir: Path) -> None:
    """After a write refused by a full disk: the run folder goes unless it holds a manifest (nothing
    in it can be read as a run), and so do the cache records Prefect left half-written (the store's
    own partial files were removed where they failed, tasks.store.scratch)."""
    if not (run_dir / "manifest.json").exists():
        shutil.rmtree(run_dir, ignore_errors=True)
    sweep_partial_records(min_age_s=0.0)


def _plan(scenario, terrain, origin, local_metric, max_iterations, time_limit_s, deterministic, run_id,
          strategy=None, diagnose_s: float = DIAGNOSIS_UNIT_S) -> dict:
    run = _open_run(scenario, terrain, origin, local_metric, max_iterations, time_limit_s, deterministic, run_id,
                    strategy)
    run.diagnose_s = diagnose_s
    grid, tin = _terrain_stages(run, local_metric)
    coverage, hit = run.stage(coverage_stage, "coverage-maps", scenario_json=run.scenario_json, grid=grid)
    run.manifest.record_stage("coverage-maps", hit, {name: ref.model_dump() for name, ref in coverage.items()})
    run.say(f"coverage of {len(coverage)} base station(s){' (cached)' if hit else ''}")
    status, results = _radio_loop(run, grid, tin, coverage, max_iterations)
    return _finish(run, status, results, grid, coverage)


def _finish(run: _Run, status: str, results: list, grid, coverage: dict | None) -> dict:
    """The run's status, reports and final manifest; the run's summary."""
    manifest = run.manifest
    manifest.status = status
    write = write_run_reports if run.prefect else write_run_reports.fn
    manifest.reports = write(str(run.run_dir), run.scenario_json, results, grid, manifest.as_dict(), coverage=coverage)
    manifest.write(run.run_dir)
    run.artifact(create_markdown_artifact, key="run-summary", markdown=manifest.summary_markdown(),
                 description=run.run_id)
    return {"run_id": run.run_id, "run_dir": str(run.run_dir), "status": status, "iterations": len(manifest.iterations)}


#: the status of a single solve (plan_single_run) that gave a plan
PLANNED = "planned"


def plan_single_run(scenario: str, terrain: str | None = None, origin: list[float] | None = None,
                    local_metric: bool = False, time_limit_s: float | None = None, deterministic: bool | None = None,
                    run_id: str | None = None, run_dir: Path | None = None, strategy: dict | None = None,
                    threads: int | None = None, diagnose_s: float = DIAGNOSIS_UNIT_S, progress: bool = True) -> dict:
    """One solve of a scenario (no radio loop) as a run: the same stages as the flow, called directly
    (no Prefect, no cache), into ``run_dir`` (default artifacts/runs/<run_id>). A scenario without a
    communication section is planned too (no links then). The status is :data:`PLANNED` with a plan,
    else the loop's "infeasible" (diagnosed for ``diagnose_s`` seconds per constraint group; 0: not)
    or "no_plan". Returns the run's summary with the solve's (``solve``) and the model's size (``size``)."""
    run_id = run_id or new_run_id()
    run = _open_run(scenario, terrain, origin, local_metric, 1, time_limit_s, deterministic, run_id, strategy,
                    prefect=False, run_dir=run_dir, threads=threads, progress=progress)
    try:
        grid, tin = _terrain_stages(run, local_metric)
        r_con = None if run.sc.communication is None else save_array(initial_r_con_m(run.sc), "r-con")
        record = iteration_record(1, r_con, None, None)
        solved = _solve_iteration(run, 1, record, tin, grid, r_con, None, None)
        links, status = None, PLANNED
        if solved["plan"] is None:
            status = _no_plan(run, 1, record, solved, tin, r_con, None, diagnose_s)
        else:
            n_violated = None
            if run.sc.communication is not None:
                links, _ = run.stage(analyse_plan_links, "analyse-links [iteration 1]", scenario_json=run.scenario_json,
                                     plan=solved["plan"], grid=grid, r_con=r_con)
                n_violated = violated_links(links)
                run.say(f"iteration 1: {n_violated} violated link(s) (one solve: no R_con tightening)")
            record_links(record, solved, links, {"changes": [], "r_con": r_con, "n_violated_links": n_violated})
            run.manifest.iterations.append(record)
        done = _finish(run, status, [{"iteration": 1, "solved": solved, "links": links, "changes": []}], grid, None)
        return {**done, "solve": solved["summary"], "size": solved["size"]}
    except DiskFullError:
        if run_dir is None:  # a folder the user named is theirs: nothing in it is removed
            _leave_nothing_partial(run.run_dir)
        raise


def new_run_id() -> str:
    """A run's default id: the UTC time and a random suffix."""
    return f"{dt.datetime.now(dt.timezone.utc):%Y%m%dT%H%M%SZ}-{uuid.uuid4().hex[:6]}"


def _open_run(scenario, terrain, origin, local_metric, max_iterations, time_limit_s, deterministic, run_id,
              strategy=None, *, prefect: bool = True, run_dir: Path | None = None, threads: int | None = None,
              progress: bool = True) -> _Run:
    """The scenario loaded and checked for a radio loop (the flow's; ``prefect`` False: a single solve,
    which needs none), the run folder (default artifacts/runs/<run_id>) with its scenario.json, the DEM
    stored, the solver options and the manifest's header."""
    sc = load_scenario(scenario)
    if prefect:
        require_communication(sc, scenario)
    sweep_scratch()  # what runs killed while writing left in the store
    sweep_partial_records()  # and in the cache records
    run_dir = Path(run_dir) if run_dir is not None else artifacts_root() / "runs" / run_id
    if not prefect and (run_dir / "manifest.json").exists():  # a finished run is never written over
        raise CommandError(f"{run_dir}: already holds a run (manifest.json); give another --out or --run-id")
    run_dir.mkdir(parents=True, exist_ok=True)
    scenario_json = sc.model_dump_json()
    write_json(run_dir / "scenario.json", json.loads(scenario_json))
    dem_path, enu = scenario_dem(sc, artifacts_root() / "builtin", terrain, origin)
    frame = enu.as_dict()
    dem = store_file(dem_path, "dem")
    solver = {"time_limit_s": time_limit_s or sc.solver.time_limit_s, "mip_gap": sc.solver.mip_gap,
              "threads": threads or sc.solver.threads, "seed": sc.solver.seed, "progress": progress,
              "deterministic": sc.solver.counts_work(deterministic)}
    if strategy:
        known = set(StrategyOptions.__dataclass_fields__)
        unknown = sorted(set(strategy) - known)
        if unknown:
            raise CommandError(f"strategy: {', '.join(unknown)} is not a field of planner.strategy.options."
                               f"StrategyOptions (known: {', '.join(sorted(known))})")
        solver["strategy"] = dict(strategy)
    manifest = RunManifest(run_id=run_id, created=dt.datetime.now(dt.timezone.utc).isoformat(), scenario=sc.name,
                           scenario_sha256=hashlib.sha256(scenario_json.encode()).hexdigest(),
                           inputs={"dem": {"path": str(dem_path), "sha256": dem.sha256, "frame": frame,
                                           "local_metric": local_metric}},
                           code_version=code_version(), versions=versions(), solver=solver,
                           parameters={"max_iterations": max_iterations, "radio_loop": prefect},
                           node_numbers=node_numbers(sc))
    return _Run(sc, run_id, run_dir, scenario_json, dem_path, dem, frame, solver, manifest, prefect)


def _terrain_stages(run: _Run, local_metric: bool) -> tuple[ArtifactRef, ArtifactRef]:
    """Ingest and TIN (the budget "auto" picks, each budget tried a cached stage of its own); the
    run's terrain.tif and the frame as the ingest completed it."""
    sc, manifest = run.sc, run.manifest
    lim = sc.limits
    run.say(f"ingest DEM {run.dem_path.name}")
    grid, hit = run.stage(ingest_dem, "ingest-dem", dem=run.dem, frame=run.frame,
                          box_m=(lim.x_min_m, lim.x_max_m, lim.y_min_m, lim.y_max_m), cell_m=sc.tin.cell_m,
                          local_metric=local_metric)
    manifest.record_stage("ingest-dem", hit, grid.model_dump())
    run.say(f"TIN ({sc.tin.max_triangles} triangles at most)")
    built_tins = {}  # triangles budget -> (ArtifactRef, cache hit, Tin)

    focus = None if sc.tin.focus_m is None else {"segments_m": mission_segments_m(sc).tolist(), "radius_m": sc.tin.focus_m}

    def tin_of(budget: int | None, max_error_m: float | None = None):
        error_m = sc.tin.max_error_m if max_error_m is None else max_error_m
        ref, stage_hit = run.stage(build_tin_stage, "build-tin", grid=grid, max_error_m=error_m, max_triangles=budget,
                                   focus=focus, between_steps_m=between_steps_m(sc))
        built_tins[budget, error_m] = (ref, stage_hit, load_tin(ref.path))
        return built_tins[budget, error_m][2]

    chosen = scenario_tin(sc, tin_of)  # a budget too small is refused here
    tin, hit = next((ref, h) for ref, h, t in built_tins.values() if t is chosen)
    manifest.record_stage("build-tin", hit, tin.model_dump())
    manifest.tin = {"max_triangles": sc.tin.max_triangles, "triangles": chosen.n_triangles,
                    "max_lift_m": chosen.max_lift_m, "max_above_dem_m": chosen.max_above_m,
                    "max_above_dem_in_focus_m": chosen.summary()["max_above_focus_m"], "focus_m": sc.tin.focus_m,
                    "max_error_m": chosen.max_error_m,
                    "budgets_tried": [{"max_triangles": b, "max_error_m": e} for b, e in built_tins]}
    run.say(f"TIN: {chosen.n_triangles} triangles, lift up to {chosen.max_lift_m:.0f} m{' (cached)' if hit else ''}")
    with atomic_path(run.run_dir / "terrain.tif") as tmp:
        shutil.copyfile(grid.path, tmp)
    # the frame as the ingest completed it: its geoid undulation N from the geoid model (terrain.geoid)
    stored = terrain_lib.read_grid_geotiff(run.run_dir / "terrain.tif")
    manifest.frame = stored.frame.as_dict()
    manifest.heights = heights_statement(stored.source.vertical_datum, stored.frame)
    return grid, tin


def _radio_loop(run: _Run, grid: ArtifactRef, tin: ArtifactRef, coverage: dict, max_iterations: int) -> tuple[str, list]:
    """Iterations until the loop's stop rule (planner.loop.stopping) or the limit; each starts from the
    previous plan. Returns the run's status and per iteration its number, the solve stage's output,
    the link table and the R_con changes."""
    sc = run.sc
    r_con = save_array(initial_r_con_m(sc), "r-con")
    start: ArtifactRef | None = None
    shadows: ArtifactRef | None = None
    results = []
    fallback = None  # the last tightening's inputs, while it added link shadows: the R_con rule instead
    for k in range(1, max_iterations + 1):
        record = iteration_record(k, r_con, start, shadows)
        solved = _solve_iteration(run, k, record, tin, grid, r_con, start, shadows)
        if solved["plan"] is None and fallback is not None and k < max_iterations:
            r_con, shadows, changes = _without_new_shadows(run, k, record, fallback, grid)
            results.append({"iteration": k, "solved": solved, "links": None, "changes": changes})
            fallback = None
            continue
        if solved["plan"] is None:
            results.append({"iteration": k, "solved": solved, "links": None, "changes": []})
            return _no_plan(run, k, record, solved, tin, r_con, shadows, run.diagnose_s), results
        links, tight = _link_iteration(run, k, record, solved, grid, r_con, coverage, shadows,
                                       [r["changes"] for r in results])
        results.append({"iteration": k, "solved": solved, "links": links, "changes": tight["changes"]})
        decision = loop_status([r["changes"] for r in results])
        if decision.stop:
            if decision.oscillation:
                run.manifest.oscillation = back = decision.oscillation
                run.say(f"iteration {k}: {len(back)} violation(s) fixed earlier came back, e.g. "
                        f"{back[0]['node_a']}-{back[0]['node_b']} at step {back[0]['step']}: stopping")
            if decision.status != "converged":
                _record_kept_failing(run, results)
            return decision.status, results
        added = tight["shadows"] is not None and (shadows is None or tight["shadows"].sha256 != shadows.sha256)
        fallback = {"links": links, "r_con": r_con, "plan": solved["plan"], "shadows": shadows,
                    "earlier": [r["changes"] for r in results[:-1]]} if added else None
        r_con, start, shadows = tight["r_con"], solved["solution"], tight["shadows"] or shadows
    _record_kept_failing(run, results)
    return "iteration_limit", results


def _no_plan(run: _Run, k: int, record: dict, solved: dict, tin, r_con, shadows, diagnose_s: float) -> str:
    """Iteration ``k`` gave no plan: its status ("infeasible" or "no_plan"), its record appended to the
    manifest, and what it means: the strategy's finding within the time limit where it made one
    (planner.strategy.no_plan), else for an infeasible model a diagnosis of ``diagnose_s`` seconds per
    constraint group where that is above 0 (planner.model.diagnose)."""
    status = no_plan_status(solved["summary"]["status"])
    finding = solved["summary"].get("finding")
    if finding:  # the strategy found out within the time limit what "no plan" means
        record["finding"] = finding
        lines = NoPlanFinding(**finding).lines()
        run.manifest.diagnosis = {"iteration": k, "within_time_limit": True, "finding": finding, "causes": lines}
        for line in lines:
            run.say(f"no plan: {line}")
    elif status == "infeasible" and diagnose_s > 0:
        _diagnose(run, k, tin, r_con, shadows, diagnose_s)
    record["n_rcon_changes"] = 0
    run.manifest.iterations.append(record)
    return status


def _without_new_shadows(run: _Run, k: int, record: dict, fallback: dict, grid: ArtifactRef):
    """Iteration ``k`` found no plan with the link shadows the previous iteration added (a model that
    keeps every vehicle out of a stack of prisms can be too hard for the time limit: seen on a
    generated scenario with 7 at once): the previous iteration's links tightened by the R_con rule
    alone, without those shadows, for the next iteration. Recorded in ``record`` (``fallback``);
    returns (R_con, the shadows kept, the changes)."""
    tight, hit = run.stage(tighten_rcon, f"tighten-rcon [iteration {k}: without the new shadows]",
                           scenario_json=run.scenario_json, links=fallback["links"], r_con=fallback["r_con"],
                           plan=fallback["plan"], grid=grid, coverage=None, shadows=fallback["shadows"],
                           earlier=fallback["earlier"] or None)
    changes = [{**c, "fallback": True} for c in tight["changes"]]
    record.update({"n_rcon_changes": len([c for c in changes if not c["exhausted"]]), "n_shadow_links": 0,
                   "r_con_changes": changes, "fallback": "no plan with the link shadows added after the previous "
                                                         "iteration: its links tightened by the R_con rule instead"})
    record["cache_hit"]["tighten-rcon"] = hit
    record.setdefault("outputs", {})["r_con"] = tight["r_con"].model_dump()
    run.manifest.iterations.append(record)
    run.say(f"iteration {k}: no plan with the link shadows just added; the previous iteration's links "
            f"tightened by the R_con rule instead ({record['n_rcon_changes']} change(s)), without them")
    run.manifest.write(run.run_dir)
    return tight["r_con"], fallback["shadows"], changes


def _record_kept_failing(run: _Run, results: list) -> None:
    """The pairs and regions a loop that stopped without converging kept failing on (the manifest's
    ``kept_failing``), and one line of it on the console."""
    rows = kept_failing([r["changes"] for r in results], fixed_nodes={b.name for b in run.sc.base_stations})
    run.manifest.kept_failing = rows
    run.say(kept_failing_text(rows))


def _solve_iteration(run: _Run, k: int, record: dict, tin, grid, r_con, start, shadows) -> dict:
    """Build and solve iteration ``k`` (from ``start``, the previous plan), recorded in ``record``."""
    model, hit = run.stage(build_milp, f"build-milp [iteration {k}]", scenario_json=run.scenario_json, tin=tin,
                           r_con=r_con, shadows=shadows,  # what decides whether the solve builds it whole
                           solver={"time_limit_s": run.solver["time_limit_s"], "strategy": run.solver.get("strategy", {})})
    record["cache_hit"]["build-milp"] = hit
    if model.get("corridors"):
        run.say(f"iteration {k}: MILP of about {model['size']['binaries']} binaries and "
                f"{model['size']['growing_components']:,} terrain and data-flow components, too large to build in "
                "the time limit (no MPS file): solved in corridors around its starts; solving ...")
    else:
        run.say(f"iteration {k}: MILP {model['size']['binaries']} binaries, {model['size']['constraints']} "
                "constraints; solving ...")
    solved, hit = run.stage(solve_milp, f"solve-milp [iteration {k}]", scenario_json=run.scenario_json, tin=tin,
                            grid=grid, r_con=r_con, start=start, solver=run.solver, shadows=shadows)
    record["cache_hit"]["solve-milp"] = hit
    summary = solved["summary"]
    record_solve(record, summary, model["mps"])
    gap = "-" if summary["gap"] is None else f"{100 * summary['gap']:.1f} %"
    run.say(f"iteration {k}: {summary['status']} (from {summary.get('start')}), objective {summary['objective']}, "
            f"gap {gap}{' (cached)' if hit else ''}")
    return solved


def _diagnose(run: _Run, k: int, tin, r_con, shadows, unit_s: float = DIAGNOSIS_UNIT_S) -> None:
    """Which constraint group, and which inputs, make iteration ``k``'s model infeasible (the manifest's
    ``diagnosis``; ``unit_s`` seconds per group)."""
    diagnosis, _ = run.stage(diagnose_milp, f"diagnose-milp [iteration {k}]", scenario_json=run.scenario_json,
                             tin=tin, r_con=r_con, time_limit_s=unit_s, shadows=shadows,
                             deterministic=run.solver["deterministic"])
    run.manifest.diagnosis = {"iteration": k, **diagnosis}
    for line in diagnosis["causes"]:
        run.say(f"likely cause: {line}")


def _link_iteration(run: _Run, k: int, record: dict, solved: dict, grid, r_con, coverage, shadows, earlier):
    """ITM over the plan's links and the R_con tightening they call for; the iteration recorded and
    written (manifest and Prefect artefacts). Returns (the link table, the tightening's output)."""
    links, hit = run.stage(analyse_plan_links, f"analyse-links [iteration {k}]", scenario_json=run.scenario_json,
                           plan=solved["plan"], grid=grid, r_con=r_con)
    record["cache_hit"]["analyse-links"] = hit
    tight, hit = run.stage(tighten_rcon, f"tighten-rcon [iteration {k}]", scenario_json=run.scenario_json,
                           links=links, r_con=r_con, plan=solved["plan"], grid=grid, coverage=coverage,
                           shadows=shadows, earlier=earlier or None)
    record["cache_hit"]["tighten-rcon"] = hit
    record_links(record, solved, links, tight)
    run.manifest.iterations.append(record)
    new_shadows = sum(1 for c in tight["changes"] if c["rule"] == "shadow")
    run.say(f"iteration {k}: {len(tight['changes'])} violated link(s); R_con changes {record['n_rcon_changes']}"
            + (f"; {new_shadows} in link shadows of a base station" if new_shadows else ""))
    run.manifest.write(run.run_dir)
    run.artifact(create_table_artifact, key=f"iteration-{k}", table=[iteration_row(record)],
                 description=f"{run.sc.name}, iteration {k}")
    run.artifact(create_markdown_artifact, key=f"iteration-{k}-summary", markdown=iteration_markdown(run.sc.name, record),
                 description=f"{run.sc.name}, iteration {k}")
    return links, tight

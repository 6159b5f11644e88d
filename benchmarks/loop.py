"""The price of the radio loop's convergence (issue 12): the R_con loop (flows.plan_flow, a real
Prefect flow) on a scenario with each tightening rule, then, for the R_con the loop ended with, a long
from-scratch solve of the same model (the default strategy, its own time limit).

    python benchmarks/loop.py [--scenario paper-s1 ...] [--rule paper --rule itm] [--time-limit 60]
                              [--scratch-limit 600] [--scratch-gap 0] [--max-iterations 6]
                              [--terrain builtin:headland]

Per scenario and rule, as soon as it is done, it prints one line per iteration (how the solve
started, mission, gap, checker violations, R_con changes and the links they shrank), the loop's
status, iterations, final mission and total solve seconds against the from-scratch mission and gap
at the final R_con, and one JSON line with the keys scenario, rule, status, iterations,
loop_mission_s, loop_solve_s, scratch_mission_s, scratch_gap, scratch_s, iterations_table.
Runs go to a temporary artifacts folder (DTNPLAN_ARTIFACTS), so nothing is served from an earlier
run's cache.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def scenario_file(name: str, rule: str, terrain: str | None, directory: Path) -> Path:
    """``name`` with ``communication.tightening = rule`` (and the built-in terrain ``terrain``) as a file."""
    from planner import load_scenario

    data = load_scenario(name).model_dump(mode="json")
    data["communication"]["tightening"] = rule
    if terrain:
        data["terrain"] = {"dem": terrain}
    path = directory / f"{name}-{rule}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def loop_run(path: Path, run_id: str, time_limit_s: float, max_iterations: int) -> dict:
    """The flow on the scenario file ``path``; its manifest."""
    from flows.plan_flow import plan_flow

    result = plan_flow(scenario=str(path), max_iterations=max_iterations, time_limit_s=time_limit_s, run_id=run_id)
    return json.loads((Path(result["run_dir"]) / "manifest.json").read_text())


def scratch_solve(name: str | Path, r_con_m: np.ndarray, time_limit_s: float, directory: Path, mip_gap: float = 0.0,
                  link_shadows: tuple = ()) -> dict:
    """The default strategy on the final R_con and link shadows (the final iteration's model), from
    scratch, over the same terrain and TIN, to ``mip_gap`` (default 0: the whole time limit unless
    HiGHS proves the plan optimal sooner), counting work (reproducible)."""
    from planner import PlannerData, SolveOptions, build_model, extract_plan, load_scenario, verify_plan
    from planner.scenario.terrain_setup import scenario_dem, scenario_terrain
    from planner.strategy.phases import solve_with_strategy

    sc = load_scenario(name)
    grid, tin = scenario_terrain(sc, *scenario_dem(sc, directory))
    data = PlannerData(sc, tin, r_con_m=r_con_m, link_shadows=link_shadows)
    started = time.perf_counter()
    built = build_model(data)
    result = solve_with_strategy(data, SolveOptions(time_limit_s=time_limit_s, mip_gap=mip_gap, threads=1,
                                                    progress=False, deterministic=True), built=built).solve
    out = {"scratch_s": round(time.perf_counter() - started, 1), "scratch_gap": result.gap,
           "scratch_mission_s": None, "scratch_checker_ok": None}
    if result.has_plan:
        plan = extract_plan(built)
        out["scratch_mission_s"] = plan.mission_s
        out["scratch_checker_ok"] = bool(verify_plan(sc, plan, tin=tin, grid=grid, r_con_m=r_con_m).empty)
    return out


def iteration_rows(manifest: dict) -> list[dict]:
    rows = []
    for it in manifest["iterations"]:
        changes = it.get("r_con_changes") or []
        rows.append({"iteration": it["iteration"], "started_from": it.get("started_from"), "status": it["status"],
                     "mission_s": it.get("mission_s"), "gap": it.get("gap"), "solve_s": round(it["solve_s"], 1),
                     "violations": it.get("n_checker_violations"), "r_con_changes": it.get("n_rcon_changes"),
                     "links": [f"{c['node_a']}-{c['node_b']}@{c['step']}:{c['old_m']:.0f}->{c['new_m']:.0f}"
                               for c in changes]})
    return rows


def report(r: dict) -> None:
    f = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
    print(f"\n{r['scenario']} / {r['rule']}: {r['status']} after {r['iterations']} iteration(s), "
          f"loop solves {r['loop_solve_s']} s")
    for it in r["iterations_table"]:
        print(f"  {it['iteration']:>2} from {it['started_from']:<9} {it['status']:<9} mission {f(it['mission_s'], '.0f'):>4} s"
              f"  gap {f(None if it['gap'] is None else 100 * it['gap'], '5.1f')} %  {it['solve_s']:>6} s"
              f"  violations {it['violations']}  R_con {it['r_con_changes']}: {' '.join(it['links'])}")
    print(f"  final loop mission {f(r['loop_mission_s'], '.0f')} s; from scratch at the final R_con "
          f"{f(r['scratch_mission_s'], '.0f')} s (gap {f(None if r['scratch_gap'] is None else 100 * r['scratch_gap'], '.1f')} %, "
          f"{r['scratch_s']} s, checker {r['scratch_checker_ok']})")
    print(json.dumps(r, default=str), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", action="append", help="scenario name or file (default paper-s1, paper-s2)")
    parser.add_argument("--rule", action="append", choices=("paper", "itm"), help="tightening rule (default both)")
    parser.add_argument("--time-limit", type=float, default=60.0, help="seconds per loop solve (default 60)")
    parser.add_argument("--scratch-limit", type=float, default=600.0, help="seconds of the from-scratch solve")
    parser.add_argument("--scratch-gap", type=float, default=0.0,
                        help="relative gap at which the from-scratch solve stops (default 0: its whole time)")
    parser.add_argument("--max-iterations", type=int, default=6)
    parser.add_argument("--terrain", help="a built-in terrain instead of the scenario's (e.g. builtin:headland)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["DTNPLAN_ARTIFACTS"] = str(Path(tmp) / "artifacts")
        for name in args.scenario or ("paper-s1", "paper-s2"):
            for rule in args.rule or ("paper", "itm"):
                print(f"{name} / {rule}: loop (solves of {args.time_limit:g} s) ...", flush=True)
                path = scenario_file(name, rule, args.terrain, Path(tmp))
                manifest = loop_run(path, f"{name}-{rule}", args.time_limit, args.max_iterations)
                rows = iteration_rows(manifest)
                last = manifest["iterations"][-1]
                r_con = np.load(last["inputs"]["r_con"]["path"])
                from tasks.stages import load_shadows
                from tasks.store import ArtifactRef

                shadows_ref = last["inputs"].get("shadows")
                shadows = load_shadows(None if shadows_ref is None else ArtifactRef(**shadows_ref))
                print(f"{name} / {rule}: from scratch at the final R_con and {len(shadows)} link shadow(s) "
                      f"({args.scratch_limit:g} s) ...", flush=True)
                scratch = scratch_solve(path, r_con, args.scratch_limit, Path(tmp), args.scratch_gap, shadows)
                report({"scenario": name, "terrain": args.terrain or "scenario's", "rule": rule, "status": manifest["status"], "iterations": len(rows),
                        "loop_mission_s": rows[-1]["mission_s"], "loop_solve_s": round(sum(r["solve_s"] for r in rows), 1),
                        **scratch, "iterations_table": rows})


if __name__ == "__main__":
    main()

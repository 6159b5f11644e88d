"""``dtnplan audit RUN``: check every recorded hash, and re-run an iteration from its recorded inputs."""

from __future__ import annotations

import argparse

import pandas as pd

from ..errors import CommandError


def add_parser(sub) -> None:
    p = sub.add_parser("audit", help="verify a run's recorded hashes and re-run an iteration")
    p.add_argument("run", help="run id (under artifacts/runs), run folder, or latest (the newest run)")
    p.add_argument("--iteration", type=int, help="re-run this iteration from its recorded inputs (default: the last)")
    p.add_argument("--resolve", action="store_true",
                   help="also re-solve the MILP: a run in deterministic mode (the default) must give the "
                        "recorded plan byte for byte; a wall-clock-limited search (run --wall-clock) need not")
    p.set_defaults(handler=run)


def rerun_iteration(m: dict, k: int, resolve: bool) -> list[dict]:
    """Re-execute iteration k's stages from the recorded inputs; compare output hashes."""
    from flows.runs import ref
    from tasks import stages

    it = next(i for i in m["iterations"] if i["iteration"] == k)
    scenario_json = (m["_dir"] / "scenario.json").read_text()
    from planner.scenario.schema import Scenario

    scenario_json = Scenario.model_validate_json(scenario_json).model_dump_json()
    tin, grid = ref(m["stages"]["build-tin"]["output"]), ref(m["stages"]["ingest-dem"]["output"])
    r_con = ref(it["inputs"]["r_con"])
    shadows = ref(it["inputs"].get("shadows"))
    coverage = {name: ref(out) for name, out in m["stages"].get("coverage-maps", {}).get("output", {}).items()} or None
    rows = []

    def compare(what, recorded, fresh):
        rows.append({"stage": what, "recorded": recorded["sha256"][:12], "rerun": fresh.sha256[:12],
                     "match": recorded["sha256"] == fresh.sha256})

    if it["outputs"]["mps"] is not None:  # None: too large to build, solved in corridors (no MPS to compare)
        model = stages.build_milp.fn(scenario_json=scenario_json, tin=tin, r_con=r_con, shadows=shadows)
        compare("build-milp (MPS)", it["outputs"]["mps"], model["mps"])
    if "plan" in it["outputs"]:
        plan = ref(it["outputs"]["plan"])
        if "links" in it["outputs"]:  # a single solve of a scenario without radios has none
            links = stages.analyse_plan_links.fn(scenario_json=scenario_json, plan=plan, grid=grid, r_con=r_con)
            compare("analyse-links", it["outputs"]["links"], links)
            if m["parameters"].get("radio_loop", True):  # `dtnplan plan` solves once: no tightening to re-run
                earlier = [i.get("r_con_changes") or [] for i in m["iterations"] if i["iteration"] < k]
                tight = stages.tighten_rcon.fn(scenario_json=scenario_json, links=links, r_con=r_con, plan=plan,
                                               grid=grid, coverage=coverage, shadows=shadows, earlier=earlier or None)
                compare("tighten-rcon", it["outputs"]["r_con"], tight["r_con"])
        if resolve:
            solved = stages.solve_milp.fn(scenario_json=scenario_json, tin=tin, grid=grid, r_con=r_con,
                                          start=ref(it["inputs"]["start"]), solver={**m["solver"], "progress": False},
                                          shadows=shadows)
            if solved["plan"] is None:
                rows.append({"stage": "solve-milp (plan)", "recorded": it["outputs"]["plan"]["sha256"][:12],
                             "rerun": "no plan", "match": False})
            else:
                compare("solve-milp (plan)", it["outputs"]["plan"], solved["plan"])
    return rows


def _resolve_verdict(m: dict, k: int, rows: pd.DataFrame) -> bool:
    """Whether the re-solve counts: in deterministic mode it must reproduce the plan; otherwise it is
    shown and not held against the run."""
    solve = rows[rows.stage.str.startswith("solve")]
    it = next(i for i in m["iterations"] if i["iteration"] == k)
    if not m["solver"].get("deterministic"):
        print("the run was solved under a wall-clock time limit: a re-solve need not give the same plan "
              "(it was run with --wall-clock or a scenario whose solver.deterministic is false; the default is reproducible)")
        return True
    if it.get("deterministic") is False:
        print(f"iteration {k} left deterministic mode (its solve hit the wall-clock safety limit): "
              "its plan cannot be reproduced")
        return True
    if solve.empty:
        return True
    print("deterministic run: the re-solve " + ("reproduces the recorded plan byte for byte"
                                                 if bool(solve.match.all()) else "does NOT reproduce the recorded plan"))
    return bool(solve.match.all())


def run(args: argparse.Namespace) -> int:
    from flows.runs import check_hashes, load_manifest

    directory, m = load_manifest(args.run)
    m["_dir"] = directory
    hashes = pd.DataFrame(check_hashes(directory, m))
    bad = hashes[~hashes.ok]
    print(f"run {m['run_id']}: {len(hashes) - len(bad)} of {len(hashes)} recorded hashes match their files")
    if len(bad):
        print(bad[["what", "why", "path"]].to_string(index=False))
    k = args.iteration or (m["iterations"][-1]["iteration"] if m["iterations"] else None)
    ok = bad.empty
    if k is not None:
        if not any(i["iteration"] == k for i in m["iterations"]):
            raise CommandError(f"run {m['run_id']} has no iteration {k} (it has {len(m['iterations'])})")
        rows = pd.DataFrame(rerun_iteration(m, k, args.resolve))
        print(f"\niteration {k} re-run from its recorded inputs:")
        print(rows.to_string(index=False))
        ok = ok and bool(rows[~rows.stage.str.startswith("solve")].match.all())
        if args.resolve:
            resolved = _resolve_verdict(m, k, rows)
            ok = ok and resolved
    print("\naudit: " + ("every recorded output reproduces" if ok else "MISMATCH (see above)"))
    return 0 if ok else 1

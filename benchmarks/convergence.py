"""Does the radio loop converge, run after run? The real flow (flows.plan_flow), repeated on each
scenario in a fresh artefacts folder (no cache), as a user runs `dtnplan run`.

    python benchmarks/convergence.py [--scenario paper-s1 --scenario paper-s2] [--runs 5] [--time-limit 120]
                                     [--max-iterations 6] [--max-allowed 3]

Per run: status, iterations, the mission of each iteration, the links it tightened (R_con rule) and
those it found in a base station's shadow, and the last iteration's violated data-carrying links. The
summary per scenario: runs converged, within ``--max-allowed`` iterations, the final missions. Exit
status 1 when any run did not converge within ``--max-allowed`` iterations: a guard to run before
every change of the strategy or the loop.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def one_run(scenario: str, run_id: str, time_limit_s: float, max_iterations: int) -> dict:
    from flows.plan_flow import plan_flow

    result = plan_flow(scenario=scenario, max_iterations=max_iterations, time_limit_s=time_limit_s, run_id=run_id)
    m = json.loads((Path(result["run_dir"]) / "manifest.json").read_text())
    its = m["iterations"]
    return {"scenario": scenario, "run": run_id, "status": m["status"], "iterations": len(its),
            "missions_s": [it.get("mission_s") for it in its], "gaps": [it.get("gap") for it in its],
            "rcon_changes": [it.get("n_rcon_changes") for it in its],
            "shadow_links": [it.get("n_shadow_links", 0) for it in its],
            "last_violated": len(its[-1].get("r_con_changes") or []) if its else None}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", action="append")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--time-limit", type=float, default=120.0)
    parser.add_argument("--max-iterations", type=int, default=6)
    parser.add_argument("--max-allowed", type=int, default=3)
    args = parser.parse_args()
    rows = []
    for name in args.scenario or ("paper-s1", "paper-s2"):
        for k in range(args.runs):
            with tempfile.TemporaryDirectory() as tmp:
                os.environ["DTNPLAN_ARTIFACTS"] = tmp
                row = one_run(name, f"{name}-{k}", args.time_limit, args.max_iterations)
            rows.append(row)
            print(json.dumps(row), flush=True)
    failed = 0
    print()
    for name in dict.fromkeys(r["scenario"] for r in rows):
        mine = [r for r in rows if r["scenario"] == name]
        ok = [r for r in mine if r["status"] == "converged" and r["iterations"] <= args.max_allowed]
        failed += len(mine) - len(ok)
        print(f"{name}: converged within {args.max_allowed} iterations in {len(ok)} of {len(mine)} runs; iterations "
              f"{[r['iterations'] for r in mine]}; final missions {[r['missions_s'][-1] for r in mine]} s; statuses "
              f"{[r['status'] for r in mine]}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

"""A sweep's members in parallel on Dask against one after the other, in the same run: seconds and ratio.

    python benchmarks/sweep.py [--scenario FILE-OR-NAME] [--set communication.l_max_db=94,96,98,100]
                               [--workers 2] [--time-limit 20] [--max-iterations 2]

By default the members are four variants of the tests' tiny relay scenario over a flat DEM (written
into a temporary folder; their solves end at their gap, not at the time limit, so the comparison
measures work, not waiting). "One after the other" is the same sweep on a local cluster of one worker;
"parallel" on ``--workers`` workers. Each gets a fresh artifacts folder, so neither is served from the
other's cache (within a sweep the shared ingest and TIN are computed once).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", help="a scenario name or file (default: the tiny relay scenario)")
    parser.add_argument("--set", dest="settings", action="append", help="PATH=V1,V2 (default: four L_max values)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--time-limit", type=float, default=20.0, help="seconds per MILP solve")
    parser.add_argument("--max-iterations", type=int, default=2)
    args = parser.parse_args()
    from flows.sweep_flow import run_sweep
    from tests.flows.pipeline_inputs import ORIGIN, write_inputs

    settings = args.settings or ["communication.l_max_db=94,96,98,100"]
    with tempfile.TemporaryDirectory() as tmp:
        inputs = {}
        scenario = args.scenario
        if scenario is None:
            path, dem = write_inputs(Path(tmp))
            scenario, inputs = str(path), {"terrain": str(dem), "origin": ORIGIN, "local_metric": True}
        times, members = {}, 0
        for label, workers in (("one after the other", 1), ("parallel", args.workers)):
            os.environ["DTNPLAN_ARTIFACTS"] = str(Path(tmp) / label.replace(" ", "-"))
            t0 = time.perf_counter()
            result = run_sweep(scenario, settings, workers=workers, max_iterations=args.max_iterations,
                               time_limit_s=args.time_limit, sweep_id=label.replace(" ", "-"), **inputs)
            times[label] = time.perf_counter() - t0
            members = result["members"]
            print(f"{label} ({workers} worker{'s' if workers > 1 else ''}): {times[label]:.1f} s", flush=True)
    seq, par = times["one after the other"], times["parallel"]
    print(f"\n{'members':>7} {'workers':>7} {'sequential s':>13} {'parallel s':>11} {'speed-up':>9}")
    print(f"{members:7d} {args.workers:7d} {seq:13.1f} {par:11.1f} {seq / par:8.2f}x")


if __name__ == "__main__":  # Dask's worker processes import this module: no work at import
    main()

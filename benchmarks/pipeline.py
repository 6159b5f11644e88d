"""A whole pipeline run cold and fully cached, side by side: seconds and their ratio.

    python benchmarks/pipeline.py [--scenario paper-s2] [--time-limit 30] [--max-iterations 3]

Both runs use a fresh artifacts folder (so the first is cold) and one Prefect temporary server;
the second run has the same inputs, so every stage is read from the cache.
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
    parser.add_argument("--scenario", default="paper-s2")
    parser.add_argument("--time-limit", type=float, default=30.0, help="seconds per MILP solve")
    parser.add_argument("--max-iterations", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["DTNPLAN_ARTIFACTS"] = tmp
        from flows.plan_flow import plan_flow

        times = []
        for label in ("cold", "cached"):
            t0 = time.perf_counter()
            result = plan_flow(scenario=args.scenario, max_iterations=args.max_iterations, time_limit_s=args.time_limit,
                               run_id=label)
            times.append(time.perf_counter() - t0)
            print(f"{label}: {times[-1]:.1f} s, {result['status']} after {result['iterations']} iteration(s)")
    print(f"\n{'scenario':10} {'cold s':>8} {'cached s':>9} {'ratio':>7}")
    print(f"{args.scenario:10} {times[0]:8.1f} {times[1]:9.1f} {times[0] / times[1]:6.1f}x")


if __name__ == "__main__":
    main()

"""``dtnplan inspect RUN``: a run's stages, iterations, artefacts and cache status, as tables."""

from __future__ import annotations

import argparse

import pandas as pd


def add_parser(sub) -> None:
    p = sub.add_parser("inspect", help="list a run's artefacts, iterations and cache status")
    p.add_argument("run", help="run id (under artifacts/runs), run folder, or latest (the newest run)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from flows.runs import check_hashes, load_manifest

    directory, m = load_manifest(args.run)
    print(f"run {m['run_id']} ({m['scenario']}), created {m['created']}: {m.get('status', 'unfinished')}")
    print(f"code version {m['code_version'][:12]}, scenario sha256 {m['scenario_sha256'][:12]}, "
          f"DEM {m['inputs']['dem']['path']} ({m['inputs']['dem']['sha256'][:12]})")
    print("versions: " + ", ".join(f"{k} {v}" for k, v in m["versions"].items()))
    from flows.runs import recorded_artifacts

    hits = {k: v["cache_hit"] for k, v in m["stages"].items()}
    stages = [{"stage": label, "cache": "hit" if hits[label.split(" ")[0]] else "miss", "sha256": r["sha256"][:12]}
              for label, r in recorded_artifacts({"stages": m["stages"], "iterations": []})]
    rows = []
    for it in m["iterations"]:
        rows.append({"iteration": it["iteration"], "status": it["status"], "objective": it.get("objective"),
                     "gap": it.get("gap"), "mission_s": it.get("mission_s"), "checker_violations": it.get("n_checker_violations"),
                     "violated_links": it.get("n_violated_links"),
                     "r_con_changes": it.get("n_rcon_changes"), "shadow_links": it.get("n_shadow_links"),
                     "cache": " ".join(f"{k}:{'hit' if v else 'miss'}" for k, v in it["cache_hit"].items())})
    with pd.option_context("display.width", 160, "display.max_columns", 20, "display.max_colwidth", 80):
        print("\nstages:\n" + pd.DataFrame(stages).to_string(index=False))
        print("\niterations:\n" + pd.DataFrame(rows).to_string(index=False))
        files = pd.DataFrame(check_hashes(directory, m))
        print("\nartefacts:\n" + files[["what", "ok", "why", "path"]].to_string(index=False))
    return 0

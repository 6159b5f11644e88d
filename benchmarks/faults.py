"""Killed runs resume and lose nothing: ``dtnplan run --deterministic`` killed with SIGKILL at random
moments, then run again in the same artefacts folder.

    python benchmarks/faults.py [--scenario paper-s2] [--kills 10] [--time-limit 20] [--max-iterations 2] [--seed 0]
                                [--concurrent 2] [--full-disk-mib 3]

First one uninterrupted run (its final plan's sha256 and its duration D). Then, per kill, a fresh
artefacts folder: a run killed (SIGKILL to its process, as the kernel's OOM killer or a power cut
would) at a moment drawn uniformly from [1 s, D], and a re-run. Per kill: the moment, the stage the
killed run was in (its last progress line), whether the re-run completed, its final plan's sha256
against the uninterrupted run's, the stages it read from the cache, and, across the folder, the stored
artefacts whose bytes do not match their recorded sha256 (a half-written file a reader could see: must
be 0) and the scratch files a kill left behind (``.incoming-*``, never read). A SIGKILLed run's
temporary Prefect server (a child process) outlives it, as it would for a user; the script ends those.

Then ``--concurrent N`` runs at once in one fresh folder (each must complete with the uninterrupted
plan; the stages' locks let one compute what the others read), and, as root, a run whose artefacts
folder is a tmpfs of ``--full-disk-mib`` MiB (a full disk: exit 2 with one line naming the file,
no partial artefact, no run folder without a manifest), then the same folder given room (a bind of a
larger folder is not needed: the tmpfs is remounted larger) and run again to the uninterrupted plan.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DTNPLAN = [sys.executable, "-m", "flows.cli"]


def run_command(args, artifacts: Path, kill_at_s: float | None = None) -> dict:
    env = {**os.environ, "DTNPLAN_ARTIFACTS": str(artifacts), "PYTHONUNBUFFERED": "1"}
    artifacts.mkdir(parents=True, exist_ok=True)
    log = artifacts.parent / f"{artifacts.name}-{time.monotonic_ns()}.log"
    t0 = time.perf_counter()
    with open(log, "w") as out:
        proc = subprocess.Popen([*DTNPLAN, *args], cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)
        try:
            proc.wait(timeout=kill_at_s)
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)  # the run itself, not its children: as a crash would
            proc.wait()
    try:  # the orphans (a temporary Prefect server) of a killed run
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    return {"rc": proc.returncode, "s": time.perf_counter() - t0, "lines": log.read_text(errors="replace").splitlines()}


def final_plan(artifacts: Path) -> tuple[str | None, dict]:
    """The newest completed run's final plan sha256 and its stages' cache hits."""
    manifests = sorted((artifacts / "runs").glob("*/manifest.json"), key=lambda p: p.stat().st_mtime)
    for path in reversed(manifests):
        m = json.loads(path.read_text())
        planned = [it for it in m.get("iterations", []) if (it.get("outputs") or {}).get("plan")]
        if planned:
            hits = {name: v["cache_hit"] for name, v in m.get("stages", {}).items()}
            for it in m["iterations"]:
                hits.update({f"{name}@{it['iteration']}": hit for name, hit in (it.get("cache_hit") or {}).items()})
            return planned[-1]["outputs"]["plan"]["sha256"], hits
    return None, {}


def store_damage(artifacts: Path) -> tuple[int, int]:
    """(committed artefacts whose bytes do not match the sha256 in their name, scratch files left)."""
    sys.path.insert(0, str(ROOT))
    from tasks.store import sha256_file

    bad = left = 0
    store = artifacts / "store"
    for path in store.rglob("*") if store.exists() else []:
        if not path.is_file():
            continue
        if path.name.startswith(".incoming-"):
            left += 1
            continue
        digest = path.stem.split("-")[-1]
        if len(digest) >= 16 and all(c in "0123456789abcdef" for c in digest):
            if not sha256_file(path).startswith(digest):
                bad += 1
    return bad, left


def concurrent_runs(command, folder: Path, n: int, want: str) -> dict:
    """``n`` runs started together in one folder: how many completed with the uninterrupted plan."""
    env = {**os.environ, "DTNPLAN_ARTIFACTS": str(folder), "PYTHONUNBUFFERED": "1"}
    folder.mkdir(parents=True)
    procs = [subprocess.Popen([*DTNPLAN, *command, "--run-id", f"concurrent-{k}"], cwd=ROOT, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for k in range(n)]
    rcs = [p.wait() for p in procs]
    plans = []
    for k in range(n):
        m = json.loads((folder / "runs" / f"concurrent-{k}" / "manifest.json").read_text())
        planned = [it for it in m["iterations"] if (it.get("outputs") or {}).get("plan")]
        plans.append(planned[-1]["outputs"]["plan"]["sha256"] if planned else None)
    return {"runs": n, "rcs": rcs, "same_plan": sum(p == want for p in plans)}


def full_disk(command, folder: Path, mib: int, want: str) -> dict:
    """A run on a tmpfs of ``mib`` MiB, then, remounted 64 times larger, the run again."""
    folder.mkdir(parents=True)
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={mib}m", "tmpfs", str(folder)], check=True)
    try:
        full = run_command(command, folder)
        error = [ln for ln in full["lines"] if ln.startswith("dtnplan run: error:")]
        partial = [str(p) for p in folder.rglob(".incoming-*")]
        orphans = [str(p) for p in (folder / "runs").glob("*") if not (p / "manifest.json").exists()]
        subprocess.run(["mount", "-o", f"remount,size={64 * mib}m", str(folder)], check=True)
        again = run_command(command, folder)
        got, hits = final_plan(folder)
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=False)
    return {"full_rc": full["rc"], "error": error[-1][:160] if error else None, "partial_files": partial,
            "run_folders_without_manifest": orphans, "rerun_rc": again["rc"], "same_plan": got == want,
            "cache_hits": sorted(name for name, hit in hits.items() if hit)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper-s2")
    parser.add_argument("--kills", type=int, default=10)
    parser.add_argument("--time-limit", type=float, default=20.0)
    parser.add_argument("--max-iterations", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--concurrent", type=int, default=2, help="runs at once in one folder (0: none)")
    parser.add_argument("--full-disk-mib", type=int, default=3, help="the full tmpfs's size (0: no full-disk run; needs root)")
    args = parser.parse_args()
    command = ["run", args.scenario, "--deterministic", "--time-limit", f"{args.time_limit:g}",
               "--max-iterations", str(args.max_iterations)]
    rng = random.Random(args.seed)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        reference = Path(tmp) / "reference"
        whole = run_command(command, reference)
        want, _ = final_plan(reference)
        print(f"uninterrupted: rc {whole['rc']}, {whole['s']:.1f} s, plan {want}", flush=True)
        for k in range(args.kills):
            folder = Path(tmp) / f"kill-{k}"
            moment = rng.uniform(1.0, whole["s"])
            killed = run_command(command, folder, kill_at_s=moment)
            stage = next((ln.strip() for ln in reversed(killed["lines"]) if ln.strip()), "")[:70]
            again = run_command(command, folder)
            got, hits = final_plan(folder)
            bad, left = store_damage(folder)
            row = {"kill": k, "at_s": round(moment, 1), "killed_rc": killed["rc"], "last_line": stage,
                   "rerun_rc": again["rc"], "rerun_s": round(again["s"], 1), "same_plan": got == want,
                   "cache_hits": sorted(name for name, hit in hits.items() if hit), "bad_artefacts": bad,
                   "scratch_left": left}
            rows.append(row)
            print(json.dumps(row), flush=True)
        extra_ok = True
        if args.concurrent:
            c = concurrent_runs(command, Path(tmp) / "concurrent", args.concurrent, want)
            print(f"concurrent: {json.dumps(c)}", flush=True)
            extra_ok &= c["same_plan"] == c["runs"] and not any(c["rcs"])
        if args.full_disk_mib:
            f = full_disk(command, Path(tmp) / "full-disk", args.full_disk_mib, want)
            print(f"full disk: {json.dumps(f)}", flush=True)
            extra_ok &= (f["full_rc"] == 2 and f["error"] is not None and not f["partial_files"]
                         and not f["run_folders_without_manifest"] and f["rerun_rc"] == 0 and f["same_plan"])
    ok = sum(r["rerun_rc"] == 0 and r["same_plan"] and r["bad_artefacts"] == 0 for r in rows)
    print(f"\n{ok} of {len(rows)} killed runs resumed to the uninterrupted plan; "
          f"{sum(r['bad_artefacts'] for r in rows)} half-written artefacts seen; "
          f"{sum(r['scratch_left'] for r in rows)} scratch files left by the kills")
    return 0 if ok == len(rows) and extra_ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

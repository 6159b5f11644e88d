"""Reading a run folder back: its manifest, its recorded hashes, and the stages' re-execution."""

from __future__ import annotations

import json
from pathlib import Path

from tasks.settings import artifacts_root
from tasks.store import ArtifactRef, sha256_file

from .errors import RunNotFoundError


#: the run name that means the newest run under artifacts/runs
LATEST = "latest"


def latest_run() -> Path:
    """The run under artifacts/runs created last (its manifest's ``created``; RunNotFoundError where none is)."""
    root = artifacts_root() / "runs"
    created = []
    for d in root.glob("*") if root.exists() else ():
        try:
            created.append((json.loads((d / "manifest.json").read_text())["created"], d.name, d))
        except (OSError, ValueError, KeyError):
            continue  # a folder without a readable manifest is no run (one being written, or a killed one)
    if not created:
        raise RunNotFoundError(f"no run under {root} yet, so none is the latest: `dtnplan plan` or `dtnplan run` "
                               "makes one")
    return max(created)[2]


def run_dir(run: str) -> Path:
    """A run by id (under artifacts/runs), by path, or :data:`LATEST`: the newest run."""
    p = Path(run)
    if run == LATEST and not (p / "manifest.json").exists():
        return latest_run()
    if p.is_dir() and (p / "manifest.json").exists():
        return p
    candidate = artifacts_root() / "runs" / run
    if (candidate / "manifest.json").exists():
        return candidate
    known = sorted(d.name for d in (artifacts_root() / "runs").glob("*") if (d / "manifest.json").exists()) \
        if (artifacts_root() / "runs").exists() else []
    raise RunNotFoundError(f"no run {run!r} (no manifest.json there); known runs: {', '.join(known[-5:]) or 'none'}")


def load_manifest(run: str) -> tuple[Path, dict]:
    d = run_dir(run)
    return d, json.loads((d / "manifest.json").read_text())


def recorded_artifacts(manifest: dict) -> list[tuple[str, dict]]:
    """(label, ref dict) of every stored artefact the manifest names."""
    out = []
    for name, stage in manifest["stages"].items():
        output = stage["output"]
        if "path" in output:
            out.append((name, output))
        else:  # a stage with one artefact per item (coverage-maps: one map per base station)
            out += [(f"{name} {item}", r) for item, r in output.items()]
    for it in manifest["iterations"]:
        for name, ref in it.get("outputs", {}).items():
            if ref is not None:  # the MPS of a model too large to build (solved in corridors): none
                out.append((f"iteration {it['iteration']} {name}", ref))
    return out


def check_hashes(directory: Path, manifest: dict) -> list[dict]:
    """Every recorded hash against its file: rows of (what, path, ok, why)."""
    rows = []
    for label, ref in recorded_artifacts(manifest):
        path = Path(ref["path"])
        ok = path.is_file() and sha256_file(path) == ref["sha256"]
        rows.append({"what": label, "path": str(path), "ok": ok,
                     "why": "" if ok else ("missing" if not path.is_file() else "content changed")})
    for name, digest in manifest.get("reports", {}).items():
        path = directory / name
        ok = path.is_file() and sha256_file(path) == digest
        rows.append({"what": f"report {name}", "path": str(path), "ok": ok,
                     "why": "" if ok else ("missing" if not path.is_file() else "content changed")})
    return rows


def ref(d: dict | None) -> ArtifactRef | None:
    return None if d is None else ArtifactRef(**d)

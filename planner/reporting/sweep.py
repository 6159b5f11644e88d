"""A sweep's report: one row per member (``sweep.parquet``) and the figures a planner looks at (mission
time against each swept parameter)."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import pyarrow as pa  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

from terrain.atomic import atomic_path  # noqa: E402

#: the columns every sweep table has, after the swept parameters
COLUMNS = ("member", "status", "mission_s", "objective", "gap", "iterations", "checker_violations", "violated_links",
           "run_id", "error")


def member_row(k: int, params: dict, summary: dict | None, error: str | None = None) -> dict:
    """Member ``k``'s row from its run's summary (the plan flow's return value) and manifest: the final
    iteration's mission time, objective, gap and checker violations (None where it has no plan)."""
    row = {**params, "member": k, "status": "failed", "mission_s": None, "objective": None, "gap": None,
           "iterations": 0, "checker_violations": None, "violated_links": None, "run_id": None, "error": error}
    if summary is None:
        return row
    manifest = json.loads((Path(summary["run_dir"]) / "manifest.json").read_text())
    row.update(status=manifest["status"], iterations=len(manifest["iterations"]), run_id=manifest["run_id"])
    planned = [it for it in manifest["iterations"] if it.get("mission_s") is not None]
    if planned:
        last = planned[-1]
        row.update(mission_s=last["mission_s"], objective=last["objective"], gap=last["gap"],
                   checker_violations=last.get("n_checker_violations"), violated_links=last.get("n_violated_links"))
    return row


def write_sweep_report(folder: Path, rows: list[dict], parameters: list[str]) -> Path:
    """``folder/sweep.parquet`` and ``folder/figures/mission_vs_<parameter>.png`` (atomically); the table's path."""
    folder = Path(folder)
    table = pd.DataFrame(rows, columns=[*parameters, *COLUMNS])
    for name in parameters:  # a parameter's values may mix ints and floats: one type per column
        if pd.api.types.is_numeric_dtype(table[name]):
            table[name] = table[name].astype(float)
        else:
            table[name] = table[name].astype(str)
    path = folder / "sweep.parquet"
    with atomic_path(path) as tmp:
        pq.write_table(pa.Table.from_pandas(table, preserve_index=False), tmp)
    (folder / "figures").mkdir(exist_ok=True)
    for name in parameters:
        others = [p for p in parameters if p != name]
        fig, ax = plt.subplots(figsize=(5.5, 3.6))
        groups = table.groupby(others, dropna=False) if others else [((), table)]
        for key, part in groups:
            part = part.sort_values(name)
            label = ", ".join(f"{o} = {v}" for o, v in zip(others, key if isinstance(key, tuple) else (key,))) or None
            ax.plot(part[name], part["mission_s"], marker="o", label=label)
        ax.set_xlabel(name)
        ax.set_ylabel("mission time [s]")
        ax.set_title(f"mission time against {name}")
        ax.grid(alpha=0.3)
        if others:
            ax.legend(fontsize=7)
        fig.tight_layout()
        with atomic_path(folder / "figures" / f"mission_vs_{name}.png") as tmp:
            fig.savefig(tmp, format="png", dpi=110)
        plt.close(fig)
    return path

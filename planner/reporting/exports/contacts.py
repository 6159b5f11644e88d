"""DTN contact plans from the link analysis: ION ``ionadmin`` and HDTN JSON.

A contact is a maximal run of steps where a directed pair can communicate: the receiver inside the
R_con polytope of the transmitter (eq. (57)) and the path loss at most L_max, both nodes in the air.
Step i covers the time [i dt, (i + 1) dt) after the plan's start (the MILP's rate at step i lasts
the step), cut at the horizon N dt and at a vehicle's landing (the step it reaches the landing
waypoint: from there a pilot takes over): no contact outlasts either. The rate is C_max, the MILP's
link capacity: ION in bytes/s, HDTN in bits/s (8 x). One-way light time: 0 s at these ranges.

Time bases. ION: every time is relative (``+s``) to the ``@`` reference, which ``ionadmin`` takes
in whole seconds, so the exports start the plan on a whole second (flows.commands.export). ION's
``a range`` of a pair whose first node number is the lower covers both directions (ionrc(5)), so
each pair's ranges are written once, lower number first, over the union of its two directions'
contacts. HDTN: contact times count from when HDTN loads the plan (``relative``) or, with HDTN's
``--use-unix-timestamp`` option, are Unix times (``unix``).
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from planner.model.directions import unit_directions
from planner.model.solution import vehicle_positions
from planner.reporting.exports.missions import landing_index


def node_numbers(scenario) -> dict[str, int]:
    """A stable ipn node number per node: base stations first, then vehicles, in scenario order."""
    names = [b.name for b in scenario.base_stations] + [v.name for v in scenario.vehicles]
    return {name: k + 1 for k, name in enumerate(names)}


def airborne_until_s(scenario, trajectory: pd.DataFrame) -> dict[str, float]:
    """Vehicle -> the time [s] its contacts end: its landing step's time, else the horizon."""
    out = {}
    for v in scenario.vehicles:
        rows = trajectory[trajectory.vehicle == v.name].sort_values("step")
        k = landing_index(rows)
        out[v.name] = scenario.horizon_s if k is None else float(rows.step.iloc[k] * scenario.dt_s)
    return out


def contact_table(scenario, trajectory: pd.DataFrame, links: pd.DataFrame, used_only: bool = False) -> pd.DataFrame:
    """Contacts: tx, rx, first_step, last_step, start_s, stop_s, rate_mbps, used (the plan sends data)."""
    xi = unit_directions(scenario.communication.d_con)
    pos = vehicle_positions(trajectory)
    for b in scenario.base_stations:
        pos[b.name] = np.tile(np.asarray(b.position_m, dtype=float), (scenario.n_steps + 1, 1))
    until = airborne_until_s(scenario, trajectory)
    dt = scenario.dt_s
    rate = scenario.communication.c_max_mbps
    rows = []
    for (tx, rx), df in links.sort_values("step").groupby(["tx", "rx"]):
        stop_at = min(until.get(tx, scenario.horizon_s), until.get(rx, scenario.horizon_s), scenario.horizon_s)
        df = df[df.step * dt < stop_at - 1e-9]
        steps = df.step.to_numpy()
        reach = np.max(np.abs((pos[tx][steps] - pos[rx][steps]) @ xi.T), axis=1)
        ok = (reach <= df.r_con_m.to_numpy() + 1e-6) & (df.loss_db.to_numpy() <= df.l_max_db.to_numpy())
        used = df.carries_data.to_numpy(dtype=bool)
        k = 0
        while k < len(steps):
            if not ok[k]:
                k += 1
                continue
            j = k
            while j + 1 < len(steps) and ok[j + 1] and steps[j + 1] == steps[j] + 1:
                j += 1
            rows.append({"tx": tx, "rx": rx, "first_step": int(steps[k]), "last_step": int(steps[j]),
                         "start_s": float(steps[k] * dt), "stop_s": float(min((steps[j] + 1) * dt, stop_at)),
                         "rate_mbps": rate, "used": bool(used[k:j + 1].any())})
            k = j + 1
    table = pd.DataFrame(rows, columns=["tx", "rx", "first_step", "last_step", "start_s", "stop_s", "rate_mbps", "used"])
    return table[table.used].reset_index(drop=True) if used_only else table


def pair_ranges(contacts: pd.DataFrame, numbers: dict) -> list[tuple[int, int, float, float]]:
    """(lower node, higher node, start_s, stop_s): the union of each pair's contacts in both directions,
    as maximal intervals, so that every ``a range`` is written once (ionrc(5))."""
    spans: dict[tuple[int, int], list[tuple[float, float]]] = {}
    for c in contacts.itertuples():
        a, b = sorted((numbers[c.tx], numbers[c.rx]))
        spans.setdefault((a, b), []).append((c.start_s, c.stop_s))
    out = []
    for (a, b), intervals in sorted(spans.items()):
        intervals.sort()
        start, stop = intervals[0]
        for s0, s1 in intervals[1:]:
            if s0 <= stop:
                stop = max(stop, s1)
            else:
                out.append((a, b, start, stop))
                start, stop = s0, s1
        out.append((a, b, start, stop))
    return out


def ion_text(contacts: pd.DataFrame, numbers: dict, start_utc: str) -> str:
    """``ionadmin`` commands; ``start_utc`` as yyyy/mm/dd-hh:mm:ss for the ``@`` reference time."""
    lines = ["# dtnplan contact plan (ION ionadmin); rates in bytes/s; times relative to the reference",
             f"@ {start_utc}"]
    for c in contacts.itertuples():
        start, stop = int(round(c.start_s)), int(round(c.stop_s))
        lines.append(f"a contact +{start} +{stop} {numbers[c.tx]} {numbers[c.rx]} {int(round(c.rate_mbps * 1e6 / 8))}")
    for a, b, start_s, stop_s in pair_ranges(contacts, numbers):
        lines.append(f"a range +{int(round(start_s))} +{int(round(stop_s))} {a} {b} 0")
    return "\n".join(lines) + "\n"


def hdtn_json(contacts: pd.DataFrame, numbers: dict, epoch_s: float = 0.0) -> dict:
    """HDTN's contact plan; times relative to the plan's load, or Unix times with ``epoch_s`` (the
    plan start's Unix time; HDTN's --use-unix-timestamp)."""
    return {"contacts": [{"contact": k, "source": numbers[c.tx], "dest": numbers[c.rx],
                          "startTime": int(round(epoch_s + c.start_s)), "endTime": int(round(epoch_s + c.stop_s)),
                          "rateBitsPerSec": int(round(c.rate_mbps * 1e6)), "owlt": 0}
                         for k, c in enumerate(contacts.itertuples())]}


def read_ion(text: str, what: str = "contact") -> list[dict]:
    """The ``a contact`` (or, with what="range", ``a range``) commands of an ionrc text."""
    out = []
    for line in text.splitlines():
        parts = line.split()
        if parts[:2] == ["a", "range"] and what == "range":
            out.append({"start": int(parts[2].lstrip("+")), "stop": int(parts[3].lstrip("+")), "from": int(parts[4]),
                        "to": int(parts[5]), "owlt": int(parts[6])})
        elif parts[:2] == ["a", "contact"] and what == "contact":
            out.append({"start": int(parts[2].lstrip("+")), "stop": int(parts[3].lstrip("+")), "from": int(parts[4]),
                        "to": int(parts[5]), "rate_bytes": int(parts[6])})
    return out


def dumps_hdtn(doc: dict) -> str:
    return json.dumps(doc, indent=1)

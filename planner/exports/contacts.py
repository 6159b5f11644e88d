"""DTN contact plans from the link analysis: ION ``ionadmin`` and HDTN JSON.

A contact is a maximal run of steps where a directed pair can communicate: the receiver inside the
R_con polytope of the transmitter (eq. (57)) and the path loss at most L_max. Step i covers the time
[i dt, (i + 1) dt) after the plan's start (the MILP's rate at step i lasts the step). The rate is
C_max, the MILP's link capacity: ION in bytes/s, HDTN in bits/s (8 x). One-way light time: 0 s at
these ranges (written as 0; ION's ``a range`` takes whole seconds).
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from ..directions import unit_directions
from ..solution import vehicle_positions


def node_numbers(scenario) -> dict[str, int]:
    """A stable ipn node number per node: base stations first, then vehicles, in scenario order."""
    names = [b.name for b in scenario.base_stations] + [v.name for v in scenario.vehicles]
    return {name: k + 1 for k, name in enumerate(names)}


def contact_table(scenario, trajectory: pd.DataFrame, links: pd.DataFrame, used_only: bool = False) -> pd.DataFrame:
    """Contacts: tx, rx, first_step, last_step, start_s, stop_s, rate_mbps, used (the plan sends data)."""
    xi = unit_directions(scenario.communication.d_con)
    pos = vehicle_positions(trajectory)
    for b in scenario.base_stations:
        pos[b.name] = np.tile(np.asarray(b.position_m, dtype=float), (scenario.n_steps + 1, 1))
    dt = scenario.dt_s
    rate = scenario.communication.c_max_mbps
    rows = []
    for (tx, rx), df in links.sort_values("step").groupby(["tx", "rx"]):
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
                         "start_s": float(steps[k] * dt), "stop_s": float((steps[j] + 1) * dt), "rate_mbps": rate,
                         "used": bool(used[k:j + 1].any())})
            k = j + 1
    table = pd.DataFrame(rows, columns=["tx", "rx", "first_step", "last_step", "start_s", "stop_s", "rate_mbps", "used"])
    return table[table.used].reset_index(drop=True) if used_only else table


def ion_text(contacts: pd.DataFrame, numbers: dict, start_utc: str) -> str:
    """``ionadmin`` commands; ``start_utc`` as yyyy/mm/dd-hh:mm:ss for the ``@`` reference time."""
    lines = ["# dtnplan contact plan (ION ionadmin); rates in bytes/s; times relative to the reference",
             f"@ {start_utc}"]
    for c in contacts.itertuples():
        a, b = numbers[c.tx], numbers[c.rx]
        start, stop = int(round(c.start_s)), int(round(c.stop_s))
        lines.append(f"a contact +{start} +{stop} {a} {b} {int(round(c.rate_mbps * 1e6 / 8))}")
        lines.append(f"a range +{start} +{stop} {a} {b} 0")
    return "\n".join(lines) + "\n"


def hdtn_json(contacts: pd.DataFrame, numbers: dict) -> dict:
    return {"contacts": [{"contact": k, "source": numbers[c.tx], "dest": numbers[c.rx], "startTime": int(round(c.start_s)),
                          "endTime": int(round(c.stop_s)), "rateBitsPerSec": int(round(c.rate_mbps * 1e6)), "owlt": 0}
                         for k, c in enumerate(contacts.itertuples())]}


def read_ion(text: str) -> list[dict]:
    out = []
    for line in text.splitlines():
        parts = line.split()
        if parts[:2] == ["a", "contact"]:
            out.append({"start": int(parts[2].lstrip("+")), "stop": int(parts[3].lstrip("+")), "from": int(parts[4]),
                        "to": int(parts[5]), "rate_bytes": int(parts[6])})
    return out


def dumps_hdtn(doc: dict) -> str:
    return json.dumps(doc, indent=1)

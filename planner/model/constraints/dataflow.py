"""Buffered data flow with a per-message delay, eqs. (46)-(56) in [GJ], Section 3.10.

A message (s, j) is the data vehicle s gathers at step j (dt c_sensor if it is sensing). m[p, i, s, j]
is how much of it node p stores at step i, c[p, q, i, s, j] the rate p sends of it to q at step i.
By (52) no part of a message remains on any vehicle from step j + t_delay on, nor at the horizon's
end, so storage variables exist only for i in [j, j + t_delay - 1] and rates only for i in
[j, j + t_delay] (exact: the others are zero). The base station only receives (53): it has no storage
and sends nothing. One conservation equation serves every vehicle and every i >= j (48)-(49).

**The late messages share one class** (``FormulationOptions.late_message_class``): a message whose
t_delay window reaches the horizon's end (j + t_delay >= N) has the end as its only deadline (52), as
every later one has; their variables are summed into one class, indexed by the first such step
(:func:`late_step`), that gathers at each of its steps. Exact: the sum of a feasible flow is feasible
for the class, and a class flow splits into the messages first in, first out
(planner.model.solution), each delivered by the end. With t_delay = the horizon (data ferried home) a
message's variables grow with N, not N^2: the 12 km example's 196 020 rates become 3 240.
"""

from __future__ import annotations

import pyomo.environ as pyo


def late_step(data) -> int:
    """The first creation step whose message's window reaches the horizon's end (the late class's
    index); N + 1 (no class) where ``late_message_class`` is off."""
    if not data.options.late_message_class:
        return data.n + 1
    return max(data.n - data.scenario.t_delay_steps, 1)


def message_windows(data):
    """(storage index (p, i, s, j), rate index (p, q, i, s, j)) of the variables that can be nonzero;
    j of the late class is :func:`late_step`."""
    N = data.n
    delay = data.scenario.t_delay_steps
    late = late_step(data)
    P = list(data.vehicles)
    nodes = list(data.nodes)
    store, rate = [], []
    for s in P:
        for j in range(1, min(late, N) + 1):
            last = N if j == late else j + delay
            for i in range(j, min(last - 1, N - 1) + 1):
                store += [(p, i, s, j) for p in P]
            for i in range(j, min(last, N) + 1):
                rate += [(p, q, i, s, j) for p in P for q in nodes if q != p]
    return store, rate


def add_dataflow(m, data) -> None:
    s_ = data.scenario
    comm = s_.communication
    dt = s_.dt_s
    P = list(data.vehicles)
    N = data.n
    nodes = list(data.nodes)
    store, windows = message_windows(data)
    # no rates over links the bounds put out of reach (PlannerData.link_out_of_reach, prune_by_bounds)
    rate = [k for k in windows if not data.link_out_of_reach(k[0], k[1], k[2])]
    m.dataflow__m = pyo.Var(store, domain=pyo.NonNegativeReals)  # (46)
    m.dataflow__c = pyo.Var(rate, domain=pyo.NonNegativeReals)  # (47); (53): none leave the base
    stored = set(store)
    rates = set(rate)

    def held(p, i, s, j):
        return m.dataflow__m[p, i, s, j] if (p, i, s, j) in stored else 0.0

    def c(p, q, i, s, j):
        return m.dataflow__c[p, q, i, s, j] if (p, q, i, s, j) in rates else 0.0

    balance_index = sorted({(p, i, s, j) for (_p, _q, i, s, j) in windows for p in P})

    late = late_step(data)

    def balance(_, p, i, s, j):
        gathers = p == s and (i == j or j == late)  # the late class gathers at each of its steps
        gathered = comm.sensing_rate_mbps * m.sensing__b[s, i] if gathers else 0.0
        inflow = sum(c(q, p, i, s, j) for q in P if q != p)
        outflow = sum(c(p, q, i, s, j) for q in nodes if q != p)
        return held(p, i, s, j) == (held(p, i - 1, s, j) if i > j else 0.0) + dt * (gathered + inflow - outflow)

    m.dataflow__conservation = pyo.Constraint(balance_index, rule=balance)  # (48)-(49), with (52)

    # the sums of (50), (55) and (56) over the messages a node holds, sends or receives at a step, read
    # from the variables' own index (in the order of the sums over s and j, q first for the rates):
    # scanning every (s, j <= i) for every (p, i) was O(N^2) lookups, 14 s of a corridor's build at N = 360
    order = {q: k for k, q in enumerate(nodes)}
    held_at = _grouped(store, key=lambda k: (k[0], k[1]), order=lambda k: (k[2], k[3]))
    sent_at = _grouped(rate, key=lambda k: (k[0], k[2]), order=lambda k: (order[k[1]], k[3], k[4]))
    got_at = _grouped([k for k in rate if data.is_vehicle(k[1])], key=lambda k: (k[1], k[2]),
                      order=lambda k: (k[0], k[3], k[4]))

    m.dataflow__buffer = pyo.Constraint(P, range(1, N + 1), rule=lambda _, p, i: (
        sum(m.dataflow__m[k] for k in held_at[p, i]) <= s_.vehicles[p].buffer_mbit)
        if held_at.get((p, i)) else pyo.Constraint.Skip)  # (50)
    m.dataflow__message_exists = pyo.Constraint([k for k in store if k[3] != late], rule=lambda _, p, i, s, j: (
        m.dataflow__m[p, i, s, j] <= data.bigm_message() * m.sensing__b[s, j]))  # (51); the late class: by (48)

    linked = hasattr(m, "connectivity__b")  # left out only when diagnosing an infeasible model
    m.dataflow__rate_link = pyo.Constraint(rate, rule=lambda _, p, q, i, s, j: (
        m.dataflow__c[p, q, i, s, j] <= comm.c_max_mbps * (m.connectivity__b[p, q, i] if linked else 1)))  # (54)
    m.dataflow__rate_out = pyo.Constraint(P, range(1, N + 1), rule=lambda _, p, i: (
        sum(m.dataflow__c[k] for k in sent_at[p, i]) <= comm.c_max_out_mbps)
        if sent_at.get((p, i)) else pyo.Constraint.Skip)  # (55)
    m.dataflow__rate_in = pyo.Constraint(P, range(1, N + 1), rule=lambda _, p, i: (
        sum(m.dataflow__c[k] for k in got_at[p, i]) <= comm.c_max_in_mbps)
        if len(P) > 1 and got_at.get((p, i)) else pyo.Constraint.Skip)  # (56)


def _grouped(keys, key, order) -> dict:
    """``keys`` grouped by ``key(k)``, each group sorted by ``order(k)``."""
    out: dict = {}
    for k in keys:
        out.setdefault(key(k), []).append(k)
    for group in out.values():
        group.sort(key=order)
    return out

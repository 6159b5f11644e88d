"""A run's outcome in words, for the console's last lines (``dtnplan run`` and ``dtnplan plan``): the
status, the final plan's mission and gap, the independent checker's verdict and the data-carrying
links that exceed L_max by ITM over the terrain (pair, steps, how far over)."""

from __future__ import annotations

import pandas as pd

#: what each status of a run means (planner.loop.stopping.STATUSES, and ``planned`` of a single solve)
STATUS_WORDS = {
    "converged": "converged: every data-carrying link of the final plan is within L_max",
    "iteration_limit": "stopped at the iteration limit before every link met L_max",
    "r_con_exhausted": "stopped: a violated link's R_con cannot shrink further",
    "oscillating": "stopped: violations fixed earlier came back (oscillation)",
    "infeasible": "no plan: the scenario is proved infeasible (how, and what to relax first, above)",
    "no_plan": "no plan within the time limit: feasibility undecided (what was tried, and what to relax first, above)",
    "planned": "one solve (no radio loop): the plan as solved",
}
#: how many violated pairs the verdict names (the rest counted)
MAX_PAIRS = 5


def step_ranges(steps) -> str:
    """``[3, 4, 5, 9]`` as ``3-5, 9``."""
    steps = sorted(int(s) for s in steps)
    parts, start = [], None
    for i, s in enumerate(steps):
        if start is None:
            start = s
        if i == len(steps) - 1 or steps[i + 1] != s + 1:
            parts.append(f"{start}" if start == s else f"{start}-{s}")
            start = None
    return ", ".join(parts)


def violated_pairs(links: pd.DataFrame) -> list[str]:
    """One phrase per directed pair whose data-carrying link exceeds L_max: steps and the worst excess."""
    bad = links[links.violated.astype(bool)]
    out = []
    for (tx, rx), rows in sorted(bad.groupby(["tx", "rx"]), key=lambda kv: -float((kv[1].loss_db - kv[1].l_max_db).max())):
        over = float((rows.loss_db - rows.l_max_db).max())
        out.append(f"{tx} -> {rx} at step(s) {step_ranges(rows.step)}, up to {over:.1f} dB over L_max")
    return out


def final_verdict(status: str, iterations: pd.DataFrame, links: pd.DataFrame | None) -> list[str]:
    """The lines that end a run's console: status, plan, checker and links, in words."""
    lines = [f"outcome: {STATUS_WORDS.get(status, status)}"]
    planned = iterations[iterations.mission_s.notna()] if len(iterations) else iterations
    if planned.empty:
        return lines
    last = planned.iloc[-1]
    k = int(last.iteration)
    gap = "-" if pd.isna(last.gap) else f"{100 * float(last.gap):.1f} %"
    lines.append(f"final plan (iteration {k}): mission {float(last.mission_s):.0f} s, objective "
                 f"{float(last.objective):.2f}, gap {gap}")
    n_checker = int(last.n_checker_violations) if pd.notna(last.n_checker_violations) else 0
    lines.append("checker: every constraint of the model holds (independent re-check of the plan)" if n_checker == 0
                 else f"checker: {n_checker} constraint violation(s) in the plan (see report.html)")
    if links is None or links.empty:
        lines.append("links: none analysed (the scenario has no radios)")
        return lines
    final = links[links.iteration == k] if "iteration" in links else links
    pairs = violated_pairs(final)
    if not pairs:
        lines.append("links: every data-carrying link within L_max by ITM over the terrain")
    else:
        n = int(final.violated.sum())
        lines.append(f"links: {n} data-carrying link(s) over L_max by ITM over the terrain:")
        lines += [f"  {p}" for p in pairs[:MAX_PAIRS]]
        if len(pairs) > MAX_PAIRS:
            lines.append(f"  ... and {len(pairs) - MAX_PAIRS} more pair(s) (links.parquet, report.html)")
    return lines

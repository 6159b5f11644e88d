"""Figures like the paper's Figures 7-17, as PNG files (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from terrain.atomic import atomic_path  # noqa: E402

#: one colour per vehicle, for any fleet (the first three as the paper's figures)
VEHICLE_COLOURS = ("tab:red", "tab:green", "tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:pink",
                   "tab:olive", "tab:cyan", "tab:gray")


def save_figure(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def _sensing_spans(ax, trajectory):
    steps = sorted(set(trajectory[trajectory.sensing.astype(bool)].t_s))
    for t in steps:
        ax.axvspan(t - 2.5, t + 2.5, color="0.85", zorder=0)


def _draw_top_view(ax, scenario, grid, plan, title):
    cs = ax.contour(grid.x_m, grid.y_m, grid.z_m, levels=12, cmap="terrain", linewidths=0.7)
    ax.clabel(cs, fontsize=6, fmt="%.0f")
    for task in scenario.tasks:
        wp = np.array(task.waypoints_m)
        ax.plot(wp[:, 0], wp[:, 1], "ko", mfc="none", ms=8)
        ax.annotate(task.name, wp[0, :2], textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax.plot(*scenario.landing_m[:2], "ks", mfc="none", ms=9)
    for b in scenario.base_stations:
        ax.plot(*b.position_m[:2], "o", color="gold", mec="k", ms=10)
    for k, (vehicle, rows) in enumerate(plan.trajectory.groupby("vehicle")):
        ax.plot(rows.x_m, rows.y_m, "o-", color=VEHICLE_COLOURS[k % len(VEHICLE_COLOURS)], ms=3, lw=1, label=vehicle)
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal")
    ax.set_title(title)
    ax.legend(fontsize=8)


def top_view(scenario, grid, plan, title):
    """Fig. 7/9/13: the planned paths over terrain contours, waypoints and the base station."""
    fig, ax = plt.subplots(figsize=(6, 7))
    _draw_top_view(ax, scenario, grid, plan, title)
    return fig


def top_views_sheet(scenario, grid, plans: dict, missions: dict):
    """Every iteration's top view side by side on one sheet (the paper's Figs 9 and 13 compare the
    first and the last), each titled with its mission time [s]."""
    ks = sorted(plans)
    fig, axes = plt.subplots(1, len(ks), figsize=(4.6 * len(ks), 6), squeeze=False)
    for ax, k in zip(axes[0], ks):
        _draw_top_view(ax, scenario, grid, plans[k], f"iteration {k}: mission {missions.get(k)} s")
    fig.suptitle(f"{scenario.name}: the plan of every iteration")
    fig.tight_layout()
    return fig


def r_con_per_iteration(links: pd.DataFrame, title):
    """R_con of each node pair over the steps, one line per iteration (the loop's tightenings)."""
    pairs = links[links.tx < links.rx][["tx", "rx"]].drop_duplicates().itertuples(index=False)
    pairs = list(pairs)
    fig, axes = plt.subplots(len(pairs), 1, figsize=(8, 2.2 * len(pairs)), squeeze=False, sharex=True)
    for ax, (tx, rx) in zip(axes[:, 0], pairs):
        rows = links[(links.tx == tx) & (links.rx == rx)]
        for k, it in rows.groupby("iteration"):
            ax.step(it.t_s, it.r_con_m, where="mid", lw=1, label=f"iteration {k}")
        ax.set_ylabel(f"{tx}-{rx}\nR_con [m]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(title)
    axes[0, 0].legend(fontsize=7, ncol=4)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def path_loss(links: pd.DataFrame, trajectory, title):
    """Fig. 8/10/15: path loss of each node pair over time, L_max, sensing steps shaded."""
    fig, ax = plt.subplots(figsize=(8, 4))
    _sensing_spans(ax, trajectory)
    for (tx, rx), rows in links.groupby(["tx", "rx"]):
        ax.plot(rows.t_s, rows.loss_db, lw=1, label=f"{tx}->{rx}")
        used = rows[rows.carries_data]
        ax.plot(used.t_s, used.loss_db, "k.", ms=4)
    if len(links):
        ax.axhline(float(links.l_max_db.iloc[0]), color="k", ls="--", lw=1, label="L_max")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("path loss [dB]")
    ax.set_title(title)
    ax.legend(fontsize=7, ncol=3)
    return fig


def distance_vs_rcon(links: pd.DataFrame, trajectory, title):
    """Fig. 11/16: relative distance between nodes against the MILP's R_con."""
    fig, ax = plt.subplots(figsize=(8, 4))
    _sensing_spans(ax, trajectory)
    for (tx, rx), rows in links[links.tx < links.rx].groupby(["tx", "rx"]):
        line, = ax.plot(rows.t_s, rows.distance_m, lw=1, label=f"{tx}-{rx}")
        ax.plot(rows.t_s, rows.r_con_m, "--", color=line.get_color(), lw=1)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("distance [m] (dashed: R_con)")
    ax.set_title(title)
    ax.legend(fontsize=7)
    return fig


def altitude(scenario, trajectory, title):
    """Fig. 12/14: altitude of the vehicles over the terrain below them, with the box's bounds."""
    fig, ax = plt.subplots(figsize=(8, 4))
    for vehicle, rows in trajectory.groupby("vehicle"):
        line, = ax.plot(rows.t_s, rows.z_m, lw=1.2, label=vehicle)
        ax.fill_between(rows.t_s, 0, rows.ground_m, color=line.get_color(), alpha=0.15)
    ax.axhline(scenario.limits.z_max_m, color="k", ls="--", lw=0.8)
    ax.axhline(scenario.limits.z_min_m, color="k", ls="--", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("altitude, ENU z [m] (shaded: terrain)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return fig


def buffers(buffer_table: pd.DataFrame, dt_s: float, title):
    """Fig. 17: data stored at each node."""
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for node, rows in buffer_table.groupby("node"):
        ax.step(rows.step * dt_s, rows.stored_mbit, where="post", label=node)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("stored [Mbit]")
    ax.set_title(title)
    if ax.get_legend_handles_labels()[0]:  # a plan without data flows stores nothing
        ax.legend(fontsize=8)
    return fig


def solver_trace(traces: dict, title):
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for k, trace in traces.items():
        t = pd.DataFrame(trace, columns=["t_s", "incumbent", "bound"])
        line, = ax.step(t.t_s, t.incumbent, where="post", label=f"iteration {k} incumbent")
        ax.step(t.t_s, t.bound, where="post", ls="--", color=line.get_color(), alpha=0.7)
    ax.set_xlabel("solve time [s]")
    ax.set_ylabel("objective J (dashed: bound)")
    ax.set_title(title)
    ax.legend(fontsize=7)
    return fig


def write_figures(out_dir, scenario, grid, plans: dict, frames: dict, traces: dict) -> list[Path]:
    out_dir = Path(out_dir)
    paths = []
    for k, plan in plans.items():
        paths.append(save_figure(top_view(scenario, grid, plan, f"{scenario.name}: top view, iteration {k}"),
                           out_dir / f"top_view_iteration_{k}.png"))
    if plans:
        k = max(plans)
        traj = next(f for f in frames["trajectory"] if int(f.iteration.iloc[0]) == k)
        links = [f for f in frames["links"] if len(f) and int(f.iteration.iloc[0]) == k]
        if links:
            paths.append(save_figure(path_loss(links[0], traj, f"{scenario.name}: path loss, iteration {k}"),
                               out_dir / "path_loss.png"))
            paths.append(save_figure(distance_vs_rcon(links[0], traj, f"{scenario.name}: distance and R_con, iteration {k}"),
                               out_dir / "distance_r_con.png"))
        paths.append(save_figure(altitude(scenario, traj, f"{scenario.name}: altitude, iteration {k}"), out_dir / "altitude.png"))
        paths.append(save_figure(buffers(plans[k].buffers, scenario.dt_s, f"{scenario.name}: stored data, iteration {k}"),
                           out_dir / "buffers.png"))
    if plans:
        missions = {k: float(plans[k].mission_s) for k in plans}
        paths.append(save_figure(top_views_sheet(scenario, grid, plans, missions), out_dir / "top_views_all_iterations.png"))
    links_all = [f for f in frames["links"] if len(f)]
    if links_all:
        paths.append(save_figure(r_con_per_iteration(pd.concat(links_all), f"{scenario.name}: R_con per pair and iteration"),
                           out_dir / "r_con_per_iteration.png"))
    paths.append(save_figure(solver_trace(traces, f"{scenario.name}: solver incumbent and bound"), out_dir / "solver_trace.png"))
    return paths

"""Figures of a dof > 1 run: the projected trajectory with its walls, contact forces, port energy.

- `plot_trajectory`: the slave and the master scaled into the slave's frame (mu q_m) in the
  x-y plane (dof = 2) or the x-y and x-z planes (dof = 3), with every wall cut by the view:
  a plane as the line where it meets the view's plane (through the slave's mean position
  along the hidden axis; a plane parallel to the view is left out and says so), its solid side
  shaded; a box as its rectangle and a sphere as its outline circle (their projections);
- `plot_normal_forces`: each wall's normal force on the slave and its penetration over time
  (`telepass.metrics.contact_nd`), presses shaded with their verdicts;
- `plot_port_energy`: per port the work its actuator did on its device (plant, W_m and W_s)
  and its observer's margin, per axis too under `tdpc.energy = "per-axis"`.

Made without pyplot (`telepass.plotting.style`).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from telepass.io.provenance import caption
from telepass.plotting.style import legend, new_figure, save, title
from telepass.sim.signals_nd import AXES, axis_name

if TYPE_CHECKING:
    from matplotlib.figure import Figure

Result = Any  # a telepass.sim.result.Result of dof > 1

WALL_COLORS = ("k", "C3", "C4", "C5", "C6", "C8", "C9")


def views(dof: int) -> list[tuple[int, int]]:
    """The projections drawn: (horizontal axis, vertical axis) index pairs."""
    return [(0, 1)] if dof == 2 else [(0, 1), (0, 2)]


def _clip(polygon: list[tuple[float, float]], a: float, b: float, c: float):
    """The part of a convex polygon where a x + b y <= c (Sutherland-Hodgman, one edge)."""
    kept = []
    for i, p in enumerate(polygon):
        q = polygon[(i + 1) % len(polygon)]
        fp, fq = a * p[0] + b * p[1] - c, a * q[0] + b * q[1] - c
        if fp <= 0:
            kept.append(p)
        if fp * fq < 0:
            s = fp / (fp - fq)
            kept.append((p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])))
    return kept


def _plane(ax, normal, offset, view, hidden_at, color, label) -> None:
    """The plane n . q = offset in the view: its line, the solid side n . q < offset shaded."""
    i, j = view
    a, b = normal[i], normal[j]
    rest = sum(normal[k] * hidden_at[k] for k in hidden_at)
    c = offset - rest
    if abs(a) < 1e-12 and abs(b) < 1e-12:
        ax.plot([], [], color=color, ls="--", label=f"{label} (parallel to this view)")
        return
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    solid = _clip(corners, a, b, c)
    if solid:
        ax.fill(*zip(*solid, strict=True), color=color, alpha=0.08, lw=0)
    if abs(b) >= abs(a):
        xs = np.array([x0, x1])
        ax.plot(xs, (c - a * xs) / b, color=color, ls="--", lw=1, label=label)
    else:
        ys = np.array([y0, y1])
        ax.plot((c - b * ys) / a, ys, color=color, ls="--", lw=1, label=label)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)


def _walls(ax, scenario, view, hidden_at) -> None:
    from matplotlib.patches import Circle, Rectangle

    env = scenario.environment
    i, j = view
    if env.has_wall:
        _plane(ax, env.wall_normal, env.wall_position, view, hidden_at, WALL_COLORS[0],
               "wall $q_w$")
    for w, wall in enumerate(env.walls):
        color, label = WALL_COLORS[(w + 1) % len(WALL_COLORS)], f"walls.{w} ({wall.type})"
        if wall.type == "plane":
            _plane(ax, wall.normal, wall.offset, view, hidden_at, color, label)
        elif wall.type == "box":
            c, h = wall.centre, wall.half_extents
            ax.add_patch(Rectangle((c[i] - h[i], c[j] - h[j]), 2 * h[i], 2 * h[j], fc=color,
                                   ec=color, alpha=0.25, label=label))
        else:
            ax.add_patch(Circle((wall.centre[i], wall.centre[j]), wall.radius, fc=color,
                                ec=color, alpha=0.25, label=label))


def _extents(scenario, view) -> np.ndarray:
    """Corner points of every box and sphere in the view (so that the view shows them)."""
    points = []
    for wall in scenario.environment.walls:
        if wall.type != "plane":
            c = np.asarray(wall.centre)[list(view)]
            h = (np.asarray(wall.half_extents)[list(view)] if wall.type == "box"
                 else np.full(2, wall.radius))
            points += [c - h, c + h]
    return np.array(points).reshape(-1, 2)


def _limits(ax, points: np.ndarray) -> None:
    """Equal scales on both axes, around `points` (finite ones) with a margin."""
    points = points[np.isfinite(points).all(axis=1)]
    low, high = points.min(axis=0), points.max(axis=0)
    centre, half = (low + high) / 2, max(float((high - low).max()) / 2, 1e-3) * 1.15
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal", adjustable="box")


def plot_trajectory(result: Result, path: str | Path | None = None) -> Figure:
    """The slave's path and the master's scaled into the slave frame, in projection, with
    every wall; saved to `path` if given."""
    from telepass.metrics.axes import scaled_master, vector

    sc = result.scenario
    dof = sc.dof
    q_s, master = vector(result.series, "q_s", dof), scaled_master(sc, result.series)
    panels = views(dof)
    fig = new_figure((5.2 * len(panels) + 2.4, 5.0))
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, view in zip(axes, panels, strict=True):
        i, j = view
        ax.plot(master[:, i], master[:, j], color="C0", lw=2.5, alpha=0.5,
                label=r"$\mu q_m$ master, scaled")
        ax.plot(q_s[:, i], q_s[:, j], color="C1", lw=1, label="$q_s$ slave")
        ax.plot(q_s[0, i], q_s[0, j], "o", color="C1", ms=4, label="start")
        _limits(ax, np.concatenate([master[:, view], q_s[:, view], _extents(sc, view)]))
        hidden = {k: float(np.mean(q_s[:, k])) for k in range(dof) if k not in view}
        _walls(ax, sc, view, hidden)
        cut = "".join(f", {AXES[k]} = {v:.3g} m" for k, v in hidden.items())
        ax.set(xlabel=f"{AXES[i]} [m]", ylabel=f"{AXES[j]} [m]",
               title=f"{AXES[i]}-{AXES[j]} projection{cut}")
        ax.title.set_fontsize(9)
        ax.grid(alpha=0.3)
    labels = {}
    for ax in axes:  # one legend for the views, each label once
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            labels.setdefault(label, handle)
    axes[-1].legend(labels.values(), labels.keys(), loc="upper left", bbox_to_anchor=(1.01, 1.0),
                    borderaxespad=0.0, fontsize=8)
    title(fig, f"{sc.name}: trajectory in {dof}-D, TDPC '{result.tdpc.label}' (walls cut "
               "by each view: planes as lines, solid side shaded)",
          caption=caption(sc, result.tdpc.label))
    return save(fig, path)


def plot_normal_forces(result: Result, path: str | Path | None = None) -> Figure:
    """Each wall's normal force on the slave and its penetration over time."""
    from telepass.metrics.contact_nd import wall_traces
    from telepass.plotting.runs import VERDICT_COLORS

    sc = result.scenario
    traces = wall_traces(sc, result.series)
    fig = new_figure((10.5, 6.0))
    force_ax, depth_ax = fig.subplots(2, 1, sharex=True)
    for w, trace in enumerate(traces):
        color = WALL_COLORS[w % len(WALL_COLORS)] if sc.environment.has_wall else \
            WALL_COLORS[(w + 1) % len(WALL_COLORS)]
        name = "wall (paper)" if trace.key == "environment" else trace.key.split(".", 1)[1]
        force_ax.plot(result.t, trace.force, color=color, lw=1, label=f"{name}, {trace.type}")
        depth_ax.plot(result.t, 1e3 * np.maximum(trace.d, 0.0), color=color, lw=1,
                      label=f"{name}, {trace.type}")
    presses = [p for seg in result.metrics.get("segments", []) for p in seg.get("presses", [])]
    presses += [p for wall in result.metrics.get("walls", []) for p in wall["presses"]]
    for press in presses:
        force_ax.axvspan(press["start"], press["end"], color=VERDICT_COLORS[press["verdict"]],
                         alpha=0.1, lw=0)
    if not traces:
        force_ax.text(0.5, 0.5, "no wall", transform=force_ax.transAxes, ha="center")
    force_ax.set(ylabel="normal force [N]",
                 title="each wall's force on the slave along its normal; presses shaded by verdict "
                       "(green stable, olive decaying, red bouncing)")
    depth_ax.set(ylabel="penetration [mm]", xlabel="time [s]", title="penetration")
    for ax in (force_ax, depth_ax):
        ax.grid(alpha=0.3)
        ax.title.set_fontsize(9)
        if traces:
            legend(ax)
    title(fig, f"{sc.name}: contact forces along each wall's normal, TDPC "
               f"'{result.tdpc.label}'", caption=caption(sc, result.tdpc.label))
    return save(fig, path)


def plot_port_energy(result: Result, path: str | Path | None = None) -> Figure:
    """Per port: its actuator's work on its device and its observer's margin (J)."""
    sc = result.scenario
    s = result.series
    fig = new_figure((10.5, 6.0))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, (port, work, margin) in zip(axes, (("master", "W_m", "margin_m"),
                                               ("slave", "W_s", "margin_s")), strict=True):
        per_axis = axis_name(margin, 0) in s  # tdpc.energy = "per-axis"
        ax.plot(result.t, s[work], color="C0", label=f"${work}$ actuator work (plant)")
        ax.plot(result.t, s[margin], color="C2",
                label="observer margin (" + ("sum of the axes)" if per_axis else "total)"))
        for i in range(sc.dof if per_axis else 0):
            name = axis_name(margin, i)
            ax.plot(result.t, s[name], lw=0.8, ls="--", color=f"C{3 + i}",
                    label=f"margin, {AXES[i]} axis")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set(ylabel="energy [J]", title=f"{port} port")
        ax.title.set_fontsize(9)
        ax.grid(alpha=0.3)
        legend(ax)
    axes[-1].set_xlabel("time [s]")
    title(fig, f"{sc.name}: energy per port, TDPC '{result.tdpc.label}' "
               f"(energy {result.tdpc.energy})", caption=caption(sc, result.tdpc.label))
    return save(fig, path)

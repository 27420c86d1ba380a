"""Paper-style figures of runs: one run (Figs. 4-7), balances (Fig. 3), presets compared.

Made without pyplot (`telepass.plotting.style`: the conventions of every telepass figure); one
colour
per TDPC preset. `plot_run` can draw into the caller's own figure or axes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from telepass.io.provenance import caption
from telepass.plotting.style import legend as _legend
from telepass.plotting.style import new_figure
from telepass.plotting.style import save as _save
from telepass.plotting.style import title as _title

if TYPE_CHECKING:
    from matplotlib.figure import Figure

# A telepass.sim.result.Result; not imported, since Result imports this module.
Result = Any

# Same colour for a preset in every figure (plot_compare, the complementarity figures).
PRESET_COLORS = {"none": "C7", "standard": "C0", "extended-full": "C2", "extended": "C3",
                 "extended-conservative": "C4", "delayed": "C1", "delayed-extended": "C5"}


def _shade_segments(ax, result: Result, label: bool = False) -> None:
    """Mark the start of each stiffness segment after the first that the run reaches."""
    reached = [seg for seg in result.scenario.environment.segments[1:]
               if seg.start <= result.scenario.duration]
    for i, seg in enumerate(reached):
        ax.axvline(seg.start, color="0.6", lw=0.8, ls=":",
                   label="segment boundary" if label and i == 0 else None)


VERDICT_COLORS = {"stable": "C2", "decaying": "C8", "bouncing": "C3", "diverged": "C3"}


def _mark_presses(ax, result: Result) -> None:
    """Shade each press (telepass.metrics.contact) and write its verdict and rebounds above it."""
    # a press that spans a segment boundary is listed in both segments: draw it once
    presses = {(p["start"], p["end"]): p for seg in result.metrics["segments"]
               for p in seg.get("presses", [])}
    presses.update({(p["start"], p["end"]): p for wall in result.metrics.get("walls", [])
                    for p in wall["presses"]})  # the further walls' (`metrics["walls"]`)
    for (start, end), press in presses.items():
        color = VERDICT_COLORS[press["verdict"]]
        ax.axvspan(start, end, color=color, alpha=0.12, lw=0)
        text = press["verdict"] + (f" ({press['rebounds']})" if press["rebounds"] else "")
        ax.text((start + end) / 2, 0.97, text, color=color, fontsize=8, ha="center",
                va="top", transform=ax.get_xaxis_transform())


def _walls(result: Result) -> str:
    env = result.scenario.environment

    def schedule(segments):
        return ", ".join(f"{s.stiffness:g} N/m from {s.start:g} s" for s in segments)

    further = "".join(f"; walls.{i} {schedule(w.schedule())}" for i, w in enumerate(env.walls))
    return ("wall " + schedule(env.segments) if env.has_wall else "no wall") + further


def _wall_line(ax, result: Result) -> None:
    """Every wall's surface, dashed (the paper's where there is a wall to touch), hatched on
    its solid side. In 1-DOF a plane n q = offset (n = +-1) lies at q = n offset."""
    env = result.scenario.environment
    if result.scenario.dof > 1:  # the rows are along the wall's normal: the paper wall at
        # +q_w; the further walls are drawn by `telepass.plotting.trajectory_nd`
        surfaces = [(1.0, env.wall_position, "wall $q_w$")] if env.has_wall else []
    else:
        surfaces = [(env.wall_normal[0], env.wall_position, "wall $q_w$")] if env.has_wall else []
        surfaces += [(w.normal[0], w.offset, f"walls.{i}") for i, w in enumerate(env.walls)]
    for j, (n, offset, label) in enumerate(surfaces):
        ax.axhline(n * offset, color="k", lw=1, ls="--" if j == 0 else "-.", label=label)
        solid = (-math.inf, n * offset) if n > 0 else (n * offset, math.inf)
        low, high = ax.get_ylim()
        ax.axhspan(max(solid[0], low), min(solid[1], high), color="0.5", alpha=0.08, lw=0)
        ax.set_ylim(low, high)


def _panels(n: int, width: float = 10.5, fig: Figure | None = None):
    """n stacked panels sharing the time axis, in a new figure or in `fig`."""
    if fig is None:
        fig = new_figure((width, 1.2 + 2.1 * n))
    elif fig.get_layout_engine() is None:
        fig.set_layout_engine("constrained")  # room for the legends outside the axes
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)
    return fig, list(axes[:, 0])


def _positions(ax, result: Result) -> None:
    along = " along the wall's normal" if result.scenario.dof > 1 else ""
    ax.plot(result.t, result.q_m, label="$q_m$ master")
    ax.plot(result.t, result.q_s, label="$q_s$ slave")
    _wall_line(ax, result)
    _mark_presses(ax, result)
    ax.set(ylabel="position [m]",
           title=f"positions{along}; presses shaded with their contact verdict")


def _forces(ax, result: Result) -> None:
    ax.plot(result.t, result.F_m, label="$F_m$ to the user")
    ax.plot(result.t, result.F_e, label="$F_e$ environment")
    if result.tdpc.per_port or result.tdpc.two_layer:  # the force is cut: what is applied
        ax.plot(result.t, result.F_m + result.F_pas, color="C0", lw=0.8, ls="--",
                label="$F_m + F_{pas}$ applied")
    ax.set(ylabel="force [N]", title="forces")


def _balance(ax, result: Result) -> None:
    if result.tdpc.per_port:  # each port's observer (telepass.sim.ports), and the harvest balance
        ax.plot(result.t, result.margin_m, color="C0", label="margin, master port")
        ax.plot(result.t, result.margin_s, color="C1", label="margin, slave port")
        ax.plot(result.t, result.H, color="C2", lw=0.8, label="$H$ harvest balance (master)")
        title = "observer margins: energy received + credits - energy put out"
    elif result.tdpc.two_layer:  # the tanks (telepass.sim.tanks)
        ax.plot(result.t, result.tank_m, color="C0", label="tank, master")
        ax.plot(result.t, result.tank_s, color="C1", label="tank, slave")
        title = "energy tanks (two-layer)"
    else:
        ax.plot(result.t, result.H, color="C2", label="$H$ monitored balance")
        title = "monitored energy balance"
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set(ylabel="energy [J]", title=title)


def _damper(ax, result: Result) -> None:
    if result.tdpc.per_port or result.tdpc.two_layer:
        who = "tank" if result.tdpc.two_layer else "controller"
        ax.plot(result.t, result.F_pas, color="C3", label=f"$F_{{pas}}$ master {who}")
        ax.plot(result.t, result.F_pas_s, color="C4", label=f"slave {who}")
        ax.set(ylabel="force [N]", title=f"passivity {who}s' change of each force")
        return
    ax.plot(result.t, result.F_pas, color="C3", label="$F_{pas}$ modulated damper (master)")
    if result.tdpc.damper_location == "both":
        ax.plot(result.t, result.F_pas_s, color="C4", label="modulated damper (slave)")
    ax.set(ylabel="force [N]", title="modulated damper force")


def plot_run(result: Result, path: str | Path | None = None, *, fig: Figure | None = None,
             ax=None) -> Figure:
    """The paper's Figs. 4-7: positions, forces and, with TDPC, the balance H and damper force.

    Returns the figure, saved to `path` if given. `fig`: draw the panels into this (empty)
    figure; `ax`: into these axes, one per panel (2 without TDPC, 4 with), or one Axes for
    the positions panel alone. Without either, a new figure (no pyplot).
    """
    draw = [_positions, _forces, _balance, _damper][:4 if result.tdpc.enabled else 2]
    if ax is not None:
        from matplotlib.axes import Axes

        axes = [ax] if isinstance(ax, Axes) else list(getattr(ax, "flat", ax))  # or an array
        if len(axes) not in (1, len(draw)):
            raise ValueError(f"ax: give one Axes (the positions panel) or {len(draw)} "
                             f"(one per panel), not {len(axes)}")
        draw = draw[:len(axes)]
        fig = axes[0].figure
    else:
        fig, axes = _panels(len(draw), fig=fig)
    for panel, a in zip(draw, axes, strict=True):
        panel(a, result)
    axes[-1].set_xlabel("time [s]")
    for i, a in enumerate(axes):
        _shade_segments(a, result, label=i == 0)
        if ax is None:
            _legend(a)
        else:
            a.legend(fontsize=8)
        a.grid(alpha=0.3)
        a.title.set_fontsize(9)
    if ax is None:
        title = f"{result.scenario.name}: TDPC preset '{result.tdpc.label}' ({_walls(result)})"
        if result.diverged:
            title += f" - DIVERGED at {result.metrics['diverged_at']:.3f} s"
        _title(fig, title, caption=caption(result.scenario, result.tdpc.label))
    return _save(fig, path)


def plot_balances(results: Sequence[Result], labels: Sequence[str],
                  path: str | Path | None = None):
    """The paper's Fig. 3: several energy balances monitored on one and the same motion."""
    fig, axes = _panels(2)
    first = results[0]
    axes[0].plot(first.t, first.q_m, label="$q_m$ master")
    axes[0].plot(first.t, first.q_s, label="$q_s$ slave")
    axes[0].set(ylabel="position [m]", title="positions")
    for result, label in zip(results, labels, strict=True):
        axes[1].plot(result.t, result.H, label=label)
    axes[1].axhline(0.0, color="k", lw=0.8)
    axes[1].set(ylabel="energy balance H [J]", xlabel="time [s]",
                title="energy balances on this motion")
    for ax in axes:
        _legend(ax)
        ax.grid(alpha=0.3)
        ax.title.set_fontsize(9)
    _title(fig, f"{first.scenario.name}: energy balances in free space, damper off (Fig. 3)",
           caption=caption(first.scenario))
    return _save(fig, path)


# plot_compare's line styles, in the order of its presets.
_DASHES = ["-", (0, (5, 2)), (0, (1, 1.5)), (0, (6, 2, 1, 2)), (0, (2, 2))]


def _colors(results: Mapping[str, Result]) -> dict[str, str]:
    """A colour per label: the preset's own, or the next unused one when it is taken."""
    spare = [f"C{i}" for i in range(10) if f"C{i}" not in PRESET_COLORS.values()]
    spare += list(PRESET_COLORS.values())
    colors: dict[str, str] = {}
    for label, result in results.items():
        own = PRESET_COLORS.get(result.tdpc.preset)
        if own is None or own in colors.values():
            own = next((c for c in spare if c not in colors.values()), "k")
        colors[label] = own
    return colors


def plot_compare(results: Mapping[str, Result], path: str | Path | None = None, *,
                 fig: Figure | None = None) -> Figure:
    """Presets of one scenario overlaid: q_s, the force felt -F_h, F_pas and H.

    `results` maps a label to a Result. The damper and balance panels show the presets with
    TDPC and are left out when none has it. The reference lam F_e is the first run's. `fig`:
    draw into this (empty) figure instead of a new one.
    """
    colors = _colors(results)
    enabled = {k: r for k, r in results.items() if r.tdpc.enabled}
    fig, axes = _panels(4 if enabled else 2, fig=fig)
    first = next(iter(results.values()))
    # A dash pattern per preset too, so presets that coincide (free space) all stay visible.
    styles = {label: dict(color=colors[label], lw=1.4, ls=_DASHES[i % len(_DASHES)])
              for i, label in enumerate(results)}
    for label, r in results.items():
        tag = f"{label} (diverged at {r.metrics['diverged_at']:.3f} s)" if r.diverged else label
        axes[0].plot(r.t, r.q_s, label=tag, **styles[label])
        axes[1].plot(r.t, -r.F_h, **styles[label])
    _wall_line(axes[0], first)
    axes[0].set(ylabel="slave position $q_s$ [m]", title="slave position")
    lam = first.scenario.controller.force_scale
    axes[1].plot(first.t, lam * first.F_e, color="k", lw=0.8, ls="--",
                 label=f"$\\lambda F_e$ ({next(iter(results))}), ideal")
    axes[1].set(ylabel="force felt $-F_h$ [N]", title="force the operator feels")
    if enabled:
        both = False
        for label, r in enabled.items():
            axes[2].plot(r.t, r.F_pas, **styles[label])
            if r.tdpc.damper_location == "both":
                both = True
                axes[2].plot(r.t, r.F_pas_s, **{**styles[label], "lw": 0.8, "alpha": 0.6})
            axes[3].plot(r.t, r.H, **styles[label])
        if both:
            axes[2].plot([], [], color="0.3", lw=0.8, alpha=0.6, label="thin: slave damper")
        axes[2].set(ylabel="damper force $F_{pas}$ [N]", title="modulated damper force")
        axes[3].axhline(0.0, color="k", lw=0.8)
        axes[3].set(ylabel="balance $H$ [J]", title="monitored energy balance")
    axes[-1].set_xlabel("time [s]")
    for i, ax in enumerate(axes):
        _shade_segments(ax, first, label=i == 0)
        if ax.get_legend_handles_labels()[0]:
            _legend(ax)
        ax.grid(alpha=0.3)
        ax.title.set_fontsize(9)
    _title(fig, f"{first.scenario.name}: TDPC presets compared ({_walls(first)})",
           caption=caption(first.scenario, ", ".join(results)))
    return _save(fig, path)

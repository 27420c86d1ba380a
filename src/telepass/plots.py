"""Paper-style figures (matplotlib, imported lazily, Agg backend)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from telepass.result import Result


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str | Path | None):
    if path is not None:
        fig.savefig(path, dpi=120)
        _pyplot().close(fig)
    return fig


def _shade_segments(ax, result: Result) -> None:
    """Mark the start of each stiffness segment after the first."""
    for seg in result.scenario.environment.segments[1:]:
        ax.axvline(seg.start, color="0.6", lw=0.8, ls=":")


def plot_run(result: Result, path: str | Path | None = None):
    """Four panels as in the paper's Figs. 4-7: positions, forces, balance H, damper force."""
    plt = _pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True, constrained_layout=True)
    sc = result.scenario
    ax = axes[0]
    ax.plot(result.t, result.q_m, label="$q_m$ master")
    ax.plot(result.t, result.q_s, label="$q_s$ slave")
    ax.axhline(sc.environment.wall_position, color="k", lw=1, ls="--", label="wall $q_w$")
    ax.set_ylabel("position [m]")
    ax = axes[1]
    ax.plot(result.t, result.F_m, label="$F_m$ to the user")
    ax.plot(result.t, result.F_e, label="$F_e$ environment")
    ax.set_ylabel("force [N]")
    ax = axes[2]
    ax.plot(result.t, result.H, color="C2", label="$H$ monitored balance")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylabel("energy [J]")
    ax = axes[3]
    ax.plot(result.t, result.F_pas, color="C3", label="$F_{pas}$ modulated damper (master)")
    if result.tdpc.damper_location == "both":
        ax.plot(result.t, result.F_pas_s, color="C4", label="modulated damper (slave)")
    ax.set_ylabel("force [N]")
    ax.set_xlabel("time [s]")
    for ax in axes:
        _shade_segments(ax, result)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    stiff = ", ".join(f"{s.stiffness:g} N/m from {s.start:g} s" for s in sc.environment.segments)
    title = f"{sc.name}: TDPC preset '{result.tdpc.label}' (wall {stiff})"
    if result.diverged:
        title += f" - DIVERGED at {result.metrics['diverged_at']:.3f} s"
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def plot_balances(results: Sequence[Result], labels: Sequence[str],
                  path: str | Path | None = None):
    """The paper's Fig. 3: several energy balances monitored on one and the same motion."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    first = results[0]
    axes[0].plot(first.t, first.q_m, label="$q_m$ master")
    axes[0].plot(first.t, first.q_s, label="$q_s$ slave")
    axes[0].set_ylabel("position [m]")
    for result, label in zip(results, labels, strict=True):
        axes[1].plot(result.t, result.H, label=label)
    axes[1].axhline(0.0, color="k", lw=0.8)
    axes[1].set_ylabel("energy balance H [J]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.legend(loc="upper left", fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{first.scenario.name}: energy balances in free space, damper off (Fig. 3)",
                 fontsize=10)
    return _save(fig, path)

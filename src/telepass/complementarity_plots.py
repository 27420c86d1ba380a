"""Figures of `telepass complementarity`: TDPC cost against K_e, and the (K_e, mu*lam) map."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from telepass.plots import PRESET_COLORS as COLORS
from telepass.plots import _legend, _pyplot, _save, _title


def _mark_regions(ax, report: dict[str, Any], kes: np.ndarray, label: bool = True) -> None:
    guaranteed = report["fd_guaranteed_ke_max"]
    edge = kes[-1] if guaranteed is None else float(np.clip(guaranteed, kes[0], kes[-1]))
    ax.axvspan(kes[0], edge, color="C2", alpha=0.12,
               label=f"FD design guarantees (BEP), up to {edge:.4g} N/m" if label else None)
    onset = report["instability_onset_ke"]
    if onset is not None:
        ax.axvspan(onset, kes[-1], color="C3", alpha=0.08,
                   label=f"no TDPC: unstable contact, from {onset:.4g} N/m" if label else None)
        ax.axvline(onset, color="C3", lw=1, ls="--")


def plot_energy(report: dict[str, Any], path: str | Path | None = None):
    """Damper energy per preset against K_e (top) and contact episodes per press (bottom)."""
    from matplotlib.ticker import MaxNLocator

    plt = _pyplot()
    per_ke = report["per_ke"]
    kes = np.array([e["ke"] for e in per_ke])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10.5, 7), sharex=True,
                                      constrained_layout=True, height_ratios=[2, 1])
    for preset in ("standard", "extended"):
        total = [e["presets"][preset]["damper_energy"] for e in per_ke]
        contact = [e["presets"][preset]["contact"]["damper_energy"] for e in per_ke]
        top.plot(kes, total, color=COLORS[preset], marker="o", ms=3, label=f"{preset}: total")
        top.plot(kes, contact, color=COLORS[preset], ls="--", label=f"{preset}: in contact")
    _mark_regions(top, report, kes)
    activation = report["extended_activation_ke"]
    if activation is not None:
        top.axvline(activation, color="C3", lw=1, ls=":",
                    label=f"extended > {report['fraction']:.0%} of standard")
    top.set_yscale("log")
    top.set_ylabel("damper energy [J]")
    top.set_title("damper energy per preset", fontsize=9)
    _legend(top)
    top.grid(alpha=0.3, which="both")
    for preset in ("none", "standard", "extended"):
        episodes = [max(e["presets"][preset]["contact_episodes"]) for e in per_ke]
        bottom.step(kes, episodes, where="mid", color=COLORS[preset], label=preset)
    _mark_regions(bottom, report, kes, label=False)
    bottom.set_xscale("log")
    bottom.set_xlim(kes[0], kes[-1])
    bottom.set_xlabel("wall stiffness $K_e$ [N/m]")
    bottom.set_ylabel("contact episodes\nper press (max) [count]")
    bottom.yaxis.set_major_locator(MaxNLocator(integer=True))
    bottom.set_title("contact episodes per press (1: stable contact)", fontsize=9)
    _legend(bottom)
    bottom.grid(alpha=0.3, which="both")
    _title(fig, f"{report['scenario']}: TDPC damper energy against wall stiffness "
           f"(mu*lam = {report['mu_lambda']:.4g})")
    return _save(fig, path)


def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges (geometric midpoints) for a log-spaced axis."""
    logs = np.log10(values)
    mid = (logs[1:] + logs[:-1]) / 2
    step = logs[1] - logs[0] if len(logs) > 1 else 0.1
    return 10 ** np.concatenate([[logs[0] - step / 2], mid, [logs[-1] + step / 2]])


def plot_map(report: dict[str, Any], path: str | Path | None = None):
    """No-TDPC stability over (K_e, mu*lam) with the BEP bound (eq. 6) and AS line (eq. 5)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    plt = _pyplot()
    m = report["map"]
    kes, mls = np.array(m["ke"]), np.array(m["mu_lambda"])
    stable = np.array(m["none_stable"], dtype=float)
    fig, ax = plt.subplots(figsize=(10, 5.5), constrained_layout=True)
    ax.pcolormesh(_edges(kes), _edges(mls), stable, cmap=ListedColormap(["#f4b6b0", "#c8e6c9"]),
                  vmin=0, vmax=1, shading="flat")
    bep = np.array([np.nan if v is None else v for v in m["bep_mu_lambda_max"]])
    ax.plot(kes, bep, color="C0", lw=2, label="BEP bound on mu*lam, eq. (6)")
    as_max = m["absolute_stability_mu_lambda_max"]
    if as_max is not None:
        ax.axhline(as_max, color="C1", ls="--", lw=1.5,
                   label=f"absolute stability, eq. (5): {as_max:.4f}")
    ax.axhline(report["mu_lambda"], color="k", lw=1,
               label=f"scenario mu*lam = {report['mu_lambda']:.4g}")
    for i, v in enumerate(m["violations"]):
        ax.plot(v["ke"], v["mu_lambda"], "kx",
                label="unstable inside the BEP region" if i == 0 else None)
    handles, _ = ax.get_legend_handles_labels()
    handles += [Patch(color="#c8e6c9", label="no TDPC: stable contact"),
                Patch(color="#f4b6b0", label="no TDPC: bounces or diverges")]
    _legend(ax, handles=handles)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall stiffness $K_e$ [N/m]")
    ax.set_ylabel("mu*lam [-]")
    _title(fig, f"{report['scenario']}: contact stability without TDPC against the FD bounds"
           + (f" ({len(m['violations'])} VIOLATIONS)" if m["violations"] else ""))
    return _save(fig, path)

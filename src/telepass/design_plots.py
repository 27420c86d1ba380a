"""Figures of `telepass design`: the paper's Fig. 1 from numbers, Re Z_in(jw), eta(w)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from telepass.analysis.criteria import llewellyn_eta, omega_grid
from telepass.analysis.design import bep_limit_curve, has_closed_form
from telepass.analysis.twoport import Chain, environment_impedance, hybrid, input_impedance
from telepass.figures import legend as _legend
from telepass.figures import new_figure
from telepass.figures import save as _save
from telepass.figures import title as _title
from telepass.scenario import Scenario


def plot_bound_map(scenario: Scenario, report: dict, path: str | Path | None = None,
                   n: int | None = None):
    """mu*lam bound against K_e_max (BEP), the AS line and the scenario's mu*lam (Fig. 1).

    `n` stiffnesses, log-spaced over K_e_max / 50 .. 50 K_e_max (without a wall, K_e_max = 0:
    about the guaranteed stiffness; default: 400 with the closed form, 24 numeric searches
    otherwise).
    """
    closed = has_closed_form(scenario)
    be = report["bounded_environment"]
    # centred on K_e_max; without a wall (0) on the guaranteed stiffness, or Kp
    centre = be["ke_max"] or be["guaranteed_ke_max"] or scenario.controller.kp or 1000.0
    ks = np.geomspace(centre / 50, centre * 50, n or (400 if closed else 24))
    bounds = bep_limit_curve(scenario, ks)
    ml = report["mu_lambda"]
    fig = new_figure((9.5, 4.5))
    ax = fig.subplots()
    guaranteed = report["bounded_environment"]["guaranteed_ke_max"]
    edge = ks[-1] if guaranteed is None else min(max(guaranteed, ks[0]), ks[-1])
    ax.axvspan(ks[0], edge, color="C2", alpha=0.12,
               label="FD design guarantees passivity (BEP)")
    if edge < ks[-1]:
        ax.axvspan(edge, ks[-1], color="C3", alpha=0.12, label="TDPC must act")
        ax.axvline(edge, color="C3", lw=1, ls=":")
        ax.annotate(f"{edge:.4g} N/m", (edge, ml), textcoords="offset points", xytext=(4, 6),
                    fontsize=8, color="C3")
    ax.plot(ks, bounds, color="C0",
            label="BEP bound on mu*lam, eq. (6)" + ("" if closed else " (numeric)"))
    as_max = report["absolute_stability"]["mu_lambda_max"]
    if as_max is not None:
        ax.axhline(as_max, color="C1", ls="--", label=f"absolute stability, eq. (5): {as_max:.4f}")
    ax.axhline(ml, color="k", lw=1, label=f"scenario mu*lam = {ml:.4g}")
    ax.set_yscale("log")
    ax.set_xscale("log")
    ax.set_xlim(ks[0], ks[-1])
    ax.set_xlabel("maximum environment stiffness $K_e^{max}$ [N/m]")
    ax.set_ylabel("largest passive mu*lam [-]")
    _title(fig, f"{scenario.name}: mu*lam bound against environment stiffness (Fig. 1)")
    _legend(ax)
    ax.grid(alpha=0.3, which="both")
    return _save(fig, path)


def _frequency_plot(w, y, label: str, level: float, level_label: str | None, ylabel: str,
                    title: str, path):
    """One curve against log frequency with a reference level line."""
    fig = new_figure((9, 4))
    ax = fig.subplots()
    ax.semilogx(w, y, label=label)
    ax.axhline(level, color="k", lw=0.8, ls="--" if level_label else "-", label=level_label)
    ax.set_xlabel("angular frequency $\\omega$ [rad/s]")
    ax.set_ylabel(ylabel)
    _title(fig, title)
    _legend(ax)
    ax.grid(alpha=0.3, which="both")
    return _save(fig, path)


def plot_re_zin(scenario: Scenario, ke_max: float, path: str | Path | None = None):
    """Re Z_in(jw) with the slave on the stiffest wall K_e_max, and the zero line."""
    chain = Chain.from_scenario(scenario)
    w = omega_grid(chain, ke_max, n=2000)
    z = input_impedance(hybrid(chain, w), environment_impedance(w, ke_max)).real
    return _frequency_plot(w, z, f"Re $Z_{{in}}$, $K_e$ = {ke_max:g} N/m", 0.0, None,
                           "Re $Z_{in}(j\\omega)$ [Ns/m]",
                           f"{scenario.name}: input impedance seen by the human (BEP)", path)


def plot_eta(scenario: Scenario, path: str | Path | None = None):
    """Llewellyn's eta(w) with the absolute-stability threshold eta = 1."""
    chain = Chain.from_scenario(scenario)
    w = omega_grid(chain, n=2000)
    return _frequency_plot(w, llewellyn_eta(hybrid(chain, w)), "$\\eta(\\omega)$", 1.0,
                           "$\\eta$ = 1", "Llewellyn's $\\eta$ [-]",
                           f"{scenario.name}: absolute stability (Llewellyn)", path)

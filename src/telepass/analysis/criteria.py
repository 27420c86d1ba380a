"""Passivity and stability criteria on the two-port (Section III-A), evaluated numerically.

Every criterion is a minimum over frequency (and, for BEP in `telepass.analysis.bep`, over the
environment class). A grid alone can miss a narrow resonance, so the minimum is refined around
each local grid minimum with a bounded scalar minimiser.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from telepass.analysis.scalar import minimize_bounded
from telepass.analysis.twoport import (
    Chain,
    hybrid,
    terminated_poles,
)

N_OMEGA = 400  # grid points over the frequency band
POLE_TOL = 1e-9  # a pole with Re s > POLE_TOL * |s| (+ POLE_TOL) is in the right half-plane
N_REFINE = 4  # local grid minima refined


@dataclass(frozen=True)
class Verdict:
    holds: bool
    margin: float  # minimum of the criterion's margin function (>= 0 passes)
    worst_omega: float  # rad/s where the margin is smallest
    worst_stiffness: float | None = None  # N/m, BEP only


def omega_grid(chain: Chain, k_max: float = 0.0, n: int = N_OMEGA) -> np.ndarray:
    """Log grid spanning three decades either side of the chain's own rates (rad/s)."""
    g = np.abs(chain.G)
    k = g[1, 1] + g[0, 1] + k_max
    rates = [np.sqrt(k / chain.M_s), np.sqrt(g[1, 0] / chain.M_s) if g[1, 0] else 0.0,
             (chain.B_s + g[1, 3]) / chain.M_s, chain.B_m / chain.M_m, 1.0]
    rates = [r for r in rates if r > 0]
    return np.logspace(np.log10(min(rates)) - 3, np.log10(max(rates)) + 3, n)


def _local_minima(values: np.ndarray, count: int) -> np.ndarray:
    """Indices of the `count` lowest local minima of a 1-D array (ends included)."""
    padded = np.concatenate([[np.inf], values, [np.inf]])
    is_min = (padded[1:-1] <= padded[:-2]) & (padded[1:-1] <= padded[2:])
    idx = np.flatnonzero(is_min)
    return idx[np.argsort(values[idx])][:count]


def refined_minimum(fun, x: np.ndarray, refine: bool = True,
                    count: int = N_REFINE) -> tuple[float, float]:
    """(min, argmin) of a vectorised `fun` over [x[0], x[-1]]: grid, then bounded refinement
    around the `count` lowest local minima."""
    values = fun(x)
    best_i = int(np.argmin(values))
    best = (float(values[best_i]), float(x[best_i]))
    if not refine:
        return best
    for i in _local_minima(values, count):
        lo, hi = x[max(i - 1, 0)], x[min(i + 1, len(x) - 1)]
        x_min, f_min = minimize_bounded(lambda v: float(fun(np.array([v]))[0]), lo, hi,
                                        xatol=1e-13 * max(1.0, abs(lo)))
        if f_min < best[0]:
            best = (float(f_min), float(x_min))
    return best


def in_rhp(poles: np.ndarray) -> np.ndarray:
    """Which of `poles` lie in the right half-plane (beyond the POLE_TOL tolerance)."""
    return poles.real > POLE_TOL * (1.0 + np.abs(poles))


def rhp_poles(chain: Chain, K_e: float = 0.0, B_e: float = 0.0) -> np.ndarray:
    poles = terminated_poles(chain, K_e, B_e)
    return poles[in_rhp(poles)]


def raisbeck(chain: Chain, refine: bool = True) -> Verdict:
    """Two-port passivity (Raisbeck): h(jw) + h(jw)^H >= 0 for all w and no RHP poles.

    Margin: the smallest eigenvalue of the Hermitian part of h over frequency.
    """
    def fun(log_w):
        h = hybrid(chain, 10.0 ** log_w)
        herm = 0.5 * (h + np.conj(np.swapaxes(h, 1, 2)))
        return np.linalg.eigvalsh(herm)[:, 0]

    margin, x = refined_minimum(fun, np.log10(omega_grid(chain)), refine)
    return Verdict(margin >= 0.0 and rhp_poles(chain).size == 0, margin, 10.0**x)


def llewellyn_eta(h: np.ndarray) -> np.ndarray:
    """Llewellyn's eta(w) = (2 Re h11 Re h22 - Re(h12 h21)) / |h12 h21|."""
    p = h[:, 0, 1] * h[:, 1, 0]
    return (2.0 * h[:, 0, 0].real * h[:, 1, 1].real - p.real) / np.abs(p)


def _llewellyn_margin(h: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """min(Re h11, Re h22, eta - 1), computed without cancellation, times a positive weight.

    eta - 1 = (2 Re h11 Re h22 - (Re p + |p|)) / |p| with p = h12 h21; for Re p < 0,
    Re p + |p| = (Im p)^2 / (|p| - Re p). The weight makes the DC limit (where eta -> 1 for
    position-coupled chains) finite, so the margin changes sign at the bound.
    """
    p = h[:, 0, 1] * h[:, 1, 0]
    r11, r22, ap = h[:, 0, 0].real, h[:, 1, 1].real, np.abs(p)
    safe = np.where(p.real < 0, ap - p.real, 1.0)
    plus = np.where(p.real < 0, p.imag**2 / safe, p.real + ap)
    with np.errstate(divide="ignore", invalid="ignore"):
        eta_minus_1 = np.where(ap > 0, (2 * r11 * r22 - plus) / ap, np.inf)
    return np.minimum(np.minimum(r11, r22), eta_minus_1) * weight


def llewellyn(chain: Chain, refine: bool = True) -> Verdict:
    """Absolute stability (Llewellyn): Re h11 >= 0, Re h22 >= 0, eta >= 1, no RHP poles."""
    grid = omega_grid(chain)
    w0 = grid[0] * 1e3  # the chain's slowest rate

    def fun(log_w):
        w = 10.0 ** log_w
        return _llewellyn_margin(hybrid(chain, w), 1.0 + (w0 / w) ** 2)

    margin, x = refined_minimum(fun, np.log10(grid), refine)
    return Verdict(margin >= 0.0 and rhp_poles(chain).size == 0, margin, 10.0**x)

"""Passivity and stability criteria on the two-port (Section III-A), evaluated numerically.

Every criterion is a minimum over frequency (and, for BEP, over the environment class). A grid
alone can miss a narrow resonance, so the minimum is refined around each local grid minimum
with a bounded scalar (or simplex) minimiser.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from telepass.analysis.twoport import (
    Chain,
    environment_impedance,
    hybrid,
    input_impedance,
    terminated_poles,
)

N_OMEGA = 400  # grid points over the frequency band
N_STIFFNESS = 48  # grid points over the environment class
POLE_TOL = 1e-9  # a pole with Re s > POLE_TOL * |s| (+ POLE_TOL) is in the right half-plane
N_REFINE = 4  # local grid minima refined
ZOOM_POINTS, ZOOM_ROUNDS = 33, 7  # refinement: 16x narrower per round, 2.7e8 in all


@dataclass(frozen=True)
class Verdict:
    holds: bool
    margin: float  # minimum of the criterion's margin function (>= 0 passes)
    worst_omega: float  # rad/s where the margin is smallest
    worst_stiffness: float | None = None  # N/m, BEP only


def omega_grid(chain: Chain, k_max: float = 0.0, n: int = N_OMEGA) -> np.ndarray:
    """Log grid spanning three decades either side of the chain's own rates (rad/s); for the
    sampled model it ends at Nyquist, pi/T (the last point)."""
    g = np.abs(chain.G)
    k = g[1, 1] + g[0, 1] + k_max
    rates = [np.sqrt(k / chain.M_s), np.sqrt(g[1, 0] / chain.M_s) if g[1, 0] else 0.0,
             (chain.B_s + g[1, 3]) / chain.M_s, chain.B_m / chain.M_m, 1.0]
    rates = [r for r in rates if r > 0]
    top = np.log10(max(rates)) + 3
    if chain.T > 0:
        top = min(top, np.log10(np.pi / chain.T))
    return np.logspace(min(np.log10(min(rates)) - 3, top - 1), top, n)


def _local_minima(values: np.ndarray, count: int) -> np.ndarray:
    """Indices of the `count` lowest local minima of a 1-D array (ends included)."""
    padded = np.concatenate([[np.inf], values, [np.inf]])
    is_min = (padded[1:-1] <= padded[:-2]) & (padded[1:-1] <= padded[2:])
    idx = np.flatnonzero(is_min)
    return idx[np.argsort(values[idx])][:count]


def zoom_minima(fun, a: np.ndarray, b: np.ndarray, rounds: int = ZOOM_ROUNDS,
                n: int = ZOOM_POINTS):
    """Minimum of `fun` on each bracket [a_i, b_i] at once: `n` points per bracket, then the
    bracket shrinks to the best point's neighbours (by (n - 1) / 2 per round). `fun` maps an
    array of shape (brackets, n) to values of that shape; one call per round for all
    brackets. Returns (values, arguments), one per bracket."""
    t = np.linspace(0.0, 1.0, n)
    rows = np.arange(len(a))
    for _ in range(rounds):
        X = a[:, None] + (b - a)[:, None] * t[None, :]
        F = fun(X)
        j = np.argmin(F, axis=1)
        best, arg = F[rows, j], X[rows, j]
        a, b = X[rows, np.maximum(j - 1, 0)], X[rows, np.minimum(j + 1, n - 1)]
    return best, arg


def refined_minimum(fun, x: np.ndarray, refine: bool = True) -> tuple[float, float]:
    """(min, argmin) of a vectorised `fun` over [x[0], x[-1]]: grid, then a zooming
    refinement between the neighbours of each of the lowest local grid minima."""
    values = fun(x)
    best_i = int(np.argmin(values))
    best = (float(values[best_i]), float(x[best_i]))
    if not refine:
        return best
    idx = _local_minima(values, N_REFINE)
    lo, hi = x[np.maximum(idx - 1, 0)], x[np.minimum(idx + 1, len(x) - 1)]
    vals, args = zoom_minima(lambda X: fun(X.ravel()).reshape(X.shape), lo, hi)
    i = int(np.argmin(vals))
    if vals[i] < best[0]:
        best = (float(vals[i]), float(args[i]))
    return best


def rhp_poles(chain: Chain, K_e: float = 0.0, B_e: float = 0.0) -> np.ndarray:
    poles = terminated_poles(chain, K_e, B_e)
    return poles[poles.real > POLE_TOL * (1.0 + np.abs(poles))]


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


def _row_minima(chain, log_k, log_w, grid, B_e):
    """Per stiffness row, the frequency minimum refined by zooming between the neighbours of
    the row's grid minimum (a narrow resonance between grid points still pulls the nearest
    grid point down, so its basin is bracketed)."""
    j = np.argmin(grid, axis=1)
    a = log_w[np.maximum(j - 1, 0)]
    b = log_w[np.minimum(j + 1, len(log_w) - 1)]
    k = 10.0 ** log_k[:, None]

    def f(X):
        w = 10.0 ** X
        return input_impedance(hybrid(chain, w), environment_impedance(w, k, B_e)).real

    best, x = zoom_minima(f, a, b)
    values = np.minimum(best, grid.min(axis=1))
    x = np.where(grid.min(axis=1) <= best, log_w[j], x)
    return values, x


def _zoom_2d(fun, box_k, box_w, n: int = 17, rounds: int = 9):
    """Minimum of fun(log K_e, log w) in each box at once: an n x n grid per box, shrunk to
    the best point's neighbours each round (8x narrower per round for n = 17)."""
    (ka, kb), (wa, wb) = box_k, box_w
    t = np.linspace(0.0, 1.0, n)
    rows = np.arange(len(ka))
    for _ in range(rounds):
        K = ka[:, None, None] + (kb - ka)[:, None, None] * t[:, None]
        W = wa[:, None, None] + (wb - wa)[:, None, None] * t[None, :]
        F = fun(K, W).reshape(len(ka), -1)
        flat = np.argmin(F, axis=1)
        ik, iw = np.unravel_index(flat, (n, n))
        best, bk, bw = F[rows, flat], K[rows, ik, 0], W[rows, 0, iw]
        ka, kb = K[rows, np.maximum(ik - 1, 0), 0], K[rows, np.minimum(ik + 1, n - 1), 0]
        wa, wb = W[rows, 0, np.maximum(iw - 1, 0)], W[rows, 0, np.minimum(iw + 1, n - 1)]
    return best, bk, bw


def _polish(re_zin, best, k_bounds, log_w_grid, rounds: int = 2):
    """Alternate a robust frequency minimum (grid + refinement, at fixed K_e) with a bounded
    1-D zooming minimisation in log K_e (at fixed w) from the best point. A lightly damped resonance
    is a narrow diagonal valley in (K_e, w) that a 2-D simplex alone can miss."""
    value, w, k, B_e = best
    lk, lw = np.log10(k), np.log10(w)
    for _ in range(rounds):
        vw, xw = refined_minimum(lambda x, lk=lk: re_zin(lk, x), log_w_grid)
        if vw < value:
            value, lw = vw, xw
        vk, xk = zoom_minima(lambda X, lw=lw: re_zin(X, lw),
                             np.array([max(lk - 1, k_bounds[0])]),
                             np.array([min(lk + 1, k_bounds[1])]))
        if vk[0] < value:
            value, lk = float(vk[0]), float(xk[0])
    return (value, float(10.0**lw), float(10.0**lk), B_e)


def bep(chain: Chain, ke_max: float, be_range: tuple[float, float] = (0.0, 0.0),
        refine: bool = True) -> Verdict:
    """Bounded Environment Passivity: Z_in positive real for every wall 0 <= K_e <= ke_max
    (and B_e in `be_range`): no RHP poles and Re Z_in(jw) >= 0 for all w.

    Margin: min Re Z_in over the class and frequency (Ns/m); the search is a grid over
    (log K_e, log w) and B_e at its bounds, refined by zooming grids around the lowest grid
    points and a polish along each axis. K_e = 0 (free space) is included.
    """
    omegas = omega_grid(chain, ke_max)
    log_w = np.log10(omegas)
    log_k = np.log10(np.geomspace(ke_max * 1e-9, ke_max, N_STIFFNESS))
    best = (np.inf, 0.0, 0.0, 0.0)
    h = hybrid(chain, omegas)  # the open two-port does not depend on the wall
    for B_e in sorted(set(be_range)):
        def re_zin(lk, lw, B_e=B_e):
            h = hybrid(chain, 10.0 ** lw)
            return input_impedance(h, environment_impedance(10.0 ** lw, 10.0 ** lk, B_e)).real

        free = input_impedance(h, environment_impedance(omegas, 0.0, B_e)).real
        i0 = int(np.argmin(free))
        if free[i0] < best[0]:
            best = (float(free[i0]), float(omegas[i0]), 0.0, B_e)
        Z_e = environment_impedance(omegas[None, :], 10.0 ** log_k[:, None], B_e)
        grid = input_impedance(h[None, ...], Z_e).real  # (n_K, n_omega)
        if refine:
            row_val, row_lw = _row_minima(chain, log_k, log_w, grid, B_e)
            i = int(np.argmin(row_val))
            if row_val[i] < best[0]:
                best = (float(row_val[i]), float(10.0 ** row_lw[i]), float(10.0 ** log_k[i]),
                        B_e)
        order = np.argsort(grid, axis=None)[: N_REFINE if refine else 1]
        i, j = np.unravel_index(order, grid.shape)
        m = int(np.argmin(grid[i, j]))
        cand = (float(grid[i[m], j[m]]), float(omegas[j[m]]), float(10.0 ** log_k[i[m]]), B_e)
        if refine:
            box_k = log_k[np.maximum(i - 1, 0)], log_k[np.minimum(i + 1, len(log_k) - 1)]
            box_w = log_w[np.maximum(j - 1, 0)], log_w[np.minimum(j + 1, len(log_w) - 1)]
            vals, lks, lws = _zoom_2d(re_zin, box_k, box_w)
            m = int(np.argmin(vals))
            if vals[m] < cand[0]:
                cand = (float(vals[m]), float(10.0 ** lws[m]), float(10.0 ** lks[m]), B_e)
        if cand[0] < best[0]:
            best = cand
        if refine and best[3] == B_e and best[2] > 0:
            best = _polish(re_zin, best, log_k[[0, -1]], log_w)
    holds = best[0] >= 0.0 and all(rhp_poles(chain, k, b).size == 0
                                   for k in (0.0, best[2], ke_max) for b in sorted(set(be_range)))
    return Verdict(holds, best[0], best[1], best[2])

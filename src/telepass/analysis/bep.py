"""Bounded Environment Passivity (Section III-A): Z_in positive real for every spring wall
0 <= K_e <= K_e_max. The minimum of Re Z_in over the walls is exact at each frequency
(`wall_minimum`); over frequency it is a fixed log grid joined with the walls' resonances.
"""

from __future__ import annotations

import math

import numpy as np

from telepass.analysis.criteria import Verdict, in_rhp, omega_grid, refined_minimum
from telepass.analysis.twoport import Chain, hybrid, terminated_poles

BEP_PER_DECADE = 40  # grid points per decade of frequency of the BEP search
BEP_REFINE = 16  # local grid minima refined by the BEP search


def bep_frequencies(chain: Chain, ke_max: float) -> np.ndarray:
    """Log grid (rad/s) of the BEP search: the chain's own band, and up to three decades above
    the contact resonance sqrt((K + K_e_max) / M_s), capped three decades above the band.

    Beyond that cap the walls are so stiff that the worst Re Z_in has reached its rigid-wall
    limit. Points sit at fixed multiples 10^(i/BEP_PER_DECADE), so the grid of a larger
    K_e_max holds every point of a smaller one (verdicts are monotone in K_e_max).
    """
    band = omega_grid(chain, n=2)
    lo, hi = np.log10(band[0]), np.log10(band[-1])
    g = np.abs(chain.G)
    with np.errstate(over="ignore"):
        contact = 0.5 * np.log10((g[1, 1] + g[0, 1] + ke_max) / chain.M_s) + 3.0
    hi = max(hi, min(contact, hi + 3.0))
    return 10.0 ** (np.arange(np.ceil(lo * BEP_PER_DECADE), np.floor(hi * BEP_PER_DECADE) + 1)
                    / BEP_PER_DECADE)


def wall_minimum(h: np.ndarray, omega: np.ndarray, ke_max: float,
                 B_e: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Per frequency, the exact minimum of Re Z_in(jw) over the walls 0 <= K_e <= ke_max (with
    damping B_e), and the K_e where it is reached.

    Z_e = B_e + K_e / (jw); with x = K_e / w = c s / (1 - s), c = 1 / |h22|, Z_in is a Moebius
    function of s in [0, S], S = X / (c + X), X = ke_max / w (S = 1: a rigid wall), so
    Re Z_in = N(s) / Q(s) with real quadratics N, Q. Its minimum is at s = 0, s = S or a root
    of N'Q - NQ' (a quadratic) inside: no grid over K_e, no resonance too narrow to find, and a
    larger ke_max can only lower it.
    """
    w = np.asarray(omega, dtype=float)
    h11, h12, h21, h22 = h[:, 0, 0], h[:, 0, 1], h[:, 1, 0], h[:, 1, 1]
    P = h12 * h21
    with np.errstate(all="ignore"):
        c = np.clip(1.0 / np.abs(h22), 1e-300, 1e300)
        X = ke_max / w
        S = np.where(X > 0, 1.0 / (1.0 + c / X), 0.0)
        # Z_in(s) = (A s + B) / (C s + D)
        e0, e1 = B_e, -B_e - 1j * c
        D = 1.0 + h22 * B_e
        C = -D - 1j * c * h22
        A, B = h11 * C - P * e1, h11 * D - P * e0
        # scaling (A, B) and (C, D) apart moves no root of N'Q - NQ', and keeps the products
        # below finite
        num, den = np.maximum(np.abs(A), np.abs(B)), np.maximum(np.abs(C), np.abs(D))
        A, B, C, D = A / num, B / num, C / den, D / den
        p2, p1, p0 = (A * np.conj(C)).real, (A * np.conj(D) + B * np.conj(C)).real, (
            B * np.conj(D)).real
        q2, q1, q0 = np.abs(C) ** 2, 2.0 * (C * np.conj(D)).real, np.abs(D) ** 2
        roots = _real_roots(p2 * q1 - p1 * q2, 2.0 * (p2 * q0 - p0 * q2), p1 * q0 - p0 * q1)
        candidates = np.stack([np.zeros_like(S), S, *roots])  # (4, n)
        inside = (candidates >= 0.0) & (candidates <= S)
        values = np.where(inside, _re_zin(h11, P, h22, c, B_e, candidates), np.inf)
    best = np.argmin(values, axis=0)
    cols = np.arange(len(w))
    s = candidates[best, cols]
    with np.errstate(all="ignore"):
        k = np.where(s < 1.0, w * c * s / (1.0 - s), np.inf)
    return values[best, cols], np.minimum(k, ke_max)


def _real_roots(a, b, c):
    """Both real roots of a s^2 + b s + c = 0, elementwise (NaN where there is none)."""
    disc = b * b - 4.0 * a * c
    sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
    q = -0.5 * (b + np.copysign(sq, b))  # no cancellation
    linear = a == 0
    r1 = np.where(linear, -c / b, q / a)
    r2 = np.where(linear, np.nan, c / q)
    return r1, r2


def _re_zin(h11, P, h22, c, B_e, s):
    """Re Z_in at the points s (rows) of `wall_minimum`'s parametrisation; a pole: -inf."""
    near = s < 0.5  # Z_e = B_e - j c s / (1 - s) is finite; else use Y_e = 1 / Z_e
    Z_e = B_e - 1j * c * s / (1.0 - np.where(near, s, 0.0))
    Y_e = (1.0 - s) / (B_e * (1.0 - s) - 1j * c * np.where(near, 1.0, s))
    den = np.where(near, 1.0 + h22 * Z_e, h22 + Y_e)
    num = np.where(near, P * Z_e, P)
    z = (h11 - num / den).real
    return np.where((den == 0) | np.isnan(z), -np.inf, z)


def bep(chain: Chain, ke_max: float, be_range: tuple[float, float] = (0.0, 0.0),
        refine: bool = True) -> Verdict:
    """Bounded Environment Passivity: Z_in positive real for every wall 0 <= K_e <= ke_max
    (and B_e at the ends of `be_range`): no RHP poles and Re Z_in(jw) >= 0 for all w.

    Margin: min Re Z_in over the class and frequency (Ns/m). At each frequency the minimum over
    K_e is exact (`wall_minimum`); over frequency it is a fixed log grid joined with the
    resonances of the walls checked for poles (`wall_stiffnesses`), refined around every local
    minimum. ke_max = 0 is free space; ke_max = inf a rigid wall.
    """
    dampers = sorted(set(be_range))
    poles = np.concatenate([terminated_poles(chain, k, b)
                            for k in wall_stiffnesses(chain, ke_max) for b in dampers])
    log_w = with_resonances(np.log10(bep_frequencies(chain, ke_max)), poles)

    def margin(lw):
        w = 10.0 ** np.asarray(lw, dtype=float)
        h = hybrid(chain, w)
        return np.min([wall_minimum(h, w, ke_max, b)[0] for b in dampers], axis=0)

    value, x = refined_minimum(margin, log_w, refine, count=BEP_REFINE)
    w = np.array([10.0 ** x])
    h = hybrid(chain, w)
    worst = min((wall_minimum(h, w, ke_max, b) for b in dampers), key=lambda r: r[0][0])
    k_worst = float(worst[1][0])
    if math.isfinite(k_worst):
        poles = np.concatenate([poles, *(terminated_poles(chain, k_worst, b) for b in dampers)])
    return Verdict(value >= 0.0 and not in_rhp(poles).any(), value, float(w[0]), k_worst)


def wall_stiffnesses(chain: Chain, ke_max: float) -> list[float]:
    """Walls whose poles BEP checks: 0, ke_max and every power of ten below it, all at most
    the stiffness that resonates at the grid's top frequency (the rigid-wall limit)."""
    top = chain.M_s * bep_frequencies(chain, np.inf)[-1] ** 2
    cap = min(ke_max, top)
    decades = 10.0 ** np.arange(np.floor(np.log10(top)) - 18, np.log10(top) + 1)
    return [0.0, *(k for k in decades if k < cap), *([cap] if cap > 0 else [])]


def with_resonances(log_w: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """`log_w` joined with each lightly damped pole's frequency |Im p| and the points
    |Im p| -+ |Re p| about it, so a dip narrower than the grid is bracketed."""
    p = poles[np.abs(poles.imag) > np.abs(poles.real)]
    centre, half = np.abs(p.imag), np.abs(p.real)
    points = np.concatenate([centre, centre - half, centre + half])
    with np.errstate(divide="ignore", invalid="ignore"):
        extra = np.log10(points[points > 0])
    extra = extra[(extra > log_w[0]) & (extra < log_w[-1])]
    x = np.unique(np.concatenate([log_w, extra]))
    # nearly equal points would make a refinement bracket one-sided
    return x[np.concatenate([[True], np.diff(x) > 1e-13])]

"""Closed-form mu*lam bounds of the position-force chain (Willaert et al., quoted in III-A)."""

from __future__ import annotations

import math

import numpy as np


def absolute_stability_bound(M_s: float, B_m: float, B_s: float, Kp: float, Kv: float) -> float:
    """Largest mu*lam for absolute stability, eq. (5):
    min(4 B_m / (B_s + Kv), B_m (B_s + Kv) / (M_s Kp))."""
    b = B_s + Kv
    return min(4.0 * B_m / b, B_m * b / (M_s * Kp))


def bep_bound(M_s: float, B_m: float, B_s: float, Kp: float, Kv: float, Ke_max):
    """Largest mu*lam for Bounded Environment Passivity with springs 0 <= K_e <= Ke_max, eq. (6).

    B_lim = min(sqrt(2 (Kp + Ke_max) M_s), 2 sqrt(Kp M_s)); with b = B_s + Kv:
    b <= B_lim:                   B_m b / (M_s Kp) [1 + Kp/Ke_max - b^2 / (4 Ke_max M_s)]
    b >= B_lim, Ke_max <= Kp:     B_m (Kp + Ke_max)^2 / (b Kp Ke_max)
    b >= B_lim, Ke_max > Kp:      4 B_m / b

    Ke_max may be an array (the bound of each element, an array) or a number (a float).
    """
    ke = np.asarray(Ke_max, dtype=float)
    b = B_s + Kv
    b_lim = np.minimum(np.sqrt(2.0 * (Kp + ke) * M_s), 2.0 * math.sqrt(Kp * M_s))
    bound = np.where(b <= b_lim,
                     B_m * b / (M_s * Kp) * (1.0 + Kp / ke - b * b / (4.0 * ke * M_s)),
                     np.where(ke <= Kp, B_m * (Kp + ke) ** 2 / (b * Kp * ke), 4.0 * B_m / b))
    return float(bound) if bound.ndim == 0 else bound


def bep_branch(M_s: float, B_s: float, Kp: float, Kv: float, Ke_max: float) -> int:
    """Which branch (1, 2, 3) of eq. (6) applies."""
    b = B_s + Kv
    b_lim = min(math.sqrt(2.0 * (Kp + Ke_max) * M_s), 2.0 * math.sqrt(Kp * M_s))
    if b <= b_lim:
        return 1
    return 2 if Ke_max <= Kp else 3

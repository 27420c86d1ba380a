"""Continuous-time two-port of the chain master + controller + slave, from the same gain matrix
that drives the simulation (`telepass.gains.gain_matrix`, with v = s q).

Power convention of eq. (4): F_h v_m + F_e v_s is power into the system. The hybrid matrix maps
(v_m, F_e) to (F_h, v_s), so that the chain is passive iff h(jw) + h(jw)^H >= 0 (and no poles in
the right half-plane). Frequency arrays first: matrices have shape (n_omega, 2, 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from telepass.gains import gain_matrix
from telepass.scenario import Controller, Device, Scenario


@dataclass(frozen=True)
class Chain:
    """Devices and controller gains: everything the two-port depends on."""

    M_m: float
    B_m: float
    M_s: float
    B_s: float
    G: np.ndarray  # 2x6, rows (F_m, F_s), columns (q_m, q_s, v_m, v_s, F_h, F_e)

    @classmethod
    def of(cls, master: Device, slave: Device, controller: Controller) -> Chain:
        return cls(master.mass, master.damping, slave.mass, slave.damping,
                   gain_matrix(controller))

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> Chain:
        return cls.of(scenario.master, scenario.slave, scenario.controller)


def hybrid(chain: Chain, omega: np.ndarray) -> np.ndarray:
    """Hybrid matrix h(jw), shape (n_omega, 2, 2): (F_h, v_s) = h (v_m, F_e).

    Eq. (1) with (F_m, F_s) = G y and q = v / s, solved by hand for (F_h, v_s); with
    F = a_1 v_m + a_2 v_s + a_3 F_h + a_4 F_e for each actuator (a from G):
        (1 + m_3) F_h + m_2 v_s = (Z_m - m_1) v_m - m_4 F_e
        -s_3 F_h + (Z_s - s_2) v_s = s_1 v_m + (1 + s_4) F_e
    (Z = M s + B). Solved by elimination, v_s from the second row, not by a generic linear
    solve: the real parts the criteria test (B_m, B_s + Kv, ...) stay exact however far apart
    the chain's rates are (for position-force h11 is Z_m itself).
    """
    s = 1j * np.asarray(omega, dtype=float)
    m1, m2, m3, m4 = _actuator(chain.G[0], s)
    s1, s2, s3, s4 = _actuator(chain.G[1], s)
    d = chain.M_s * s + chain.B_s - s2
    h = np.empty((s.shape[0], 2, 2), dtype=complex)
    rhs = ((chain.M_m * s + chain.B_m - m1, -m4), (s1, 1.0 + s4))  # columns v_m, F_e
    for col in range(2):
        r0, r1 = rhs[0][col], rhs[1][col]
        F_h = (r0 - m2 * r1 / d) / (1.0 + m3 + m2 * s3 / d)
        h[:, 0, col] = F_h
        h[:, 1, col] = (r1 + s3 * F_h) / d
    return h


def _actuator(g: np.ndarray, s: np.ndarray):
    """(a_1, a_2, a_3, a_4) of F = g y with y = (v_m / s, v_s / s, v_m, v_s, F_h, F_e)."""
    return g[0] / s + g[2], g[1] / s + g[3], g[4], g[5]


def impedance(h: np.ndarray) -> np.ndarray:
    """Impedance form z: (F_h, F_e) = z (v_m, v_s), where h22 != 0."""
    h11, h12, h21, h22 = h[:, 0, 0], h[:, 0, 1], h[:, 1, 0], h[:, 1, 1]
    z = np.empty_like(h)
    z[:, 0, 0] = h11 - h12 * h21 / h22
    z[:, 0, 1] = h12 / h22
    z[:, 1, 0] = -h21 / h22
    z[:, 1, 1] = 1.0 / h22
    return z


def admittance(h: np.ndarray) -> np.ndarray:
    """Admittance form y: (v_m, v_s) = y (F_h, F_e), where h11 != 0."""
    h11, h12, h21, h22 = h[:, 0, 0], h[:, 0, 1], h[:, 1, 0], h[:, 1, 1]
    y = np.empty_like(h)
    y[:, 0, 0] = 1.0 / h11
    y[:, 0, 1] = -h12 / h11
    y[:, 1, 0] = h21 / h11
    y[:, 1, 1] = h22 - h12 * h21 / h11
    return y


def environment_impedance(omega: np.ndarray, K_e: float, B_e: float = 0.0) -> np.ndarray:
    """Z_e(jw) of a spring-damper wall, F_e = -Z_e v_s: K_e / (jw) + B_e."""
    return K_e / (1j * np.asarray(omega, dtype=float)) + B_e


def input_impedance(h: np.ndarray, Z_e: np.ndarray | complex) -> np.ndarray:
    """Z_in = F_h / v_m with the slave terminated by Z_e (F_e = -Z_e v_s)."""
    h11, h12, h21, h22 = h[..., 0, 0], h[..., 0, 1], h[..., 1, 0], h[..., 1, 1]
    return h11 - h12 * h21 * Z_e / (1.0 + h22 * Z_e)


def transparency_error(h: np.ndarray, Z_e: np.ndarray, mu: float, lam: float) -> np.ndarray:
    """|Z_t - lam mu Z_e| / |lam mu Z_e|: the transmitted impedance against the ideal of eq. (13)
    (v_s = mu v_m, F_h = -lam F_e give Z_t = lam mu Z_e)."""
    ideal = lam * mu * Z_e
    return np.abs(input_impedance(h, Z_e) - ideal) / np.abs(ideal)


def z_width(chain: Chain, omega: np.ndarray, K_e: float, B_e: float = 0.0) -> float:
    """Z-width: mean over log-frequency of |log10 |Z_in(stiff)| - log10 |Z_in(free)||, decades."""
    h = hybrid(chain, omega)
    free = np.abs(input_impedance(h, 0.0))
    stiff = np.abs(input_impedance(h, environment_impedance(omega, K_e, B_e)))
    gap = np.abs(np.log10(stiff) - np.log10(free))
    x = np.log10(omega)
    return float(np.trapezoid(gap, x) / (x[-1] - x[0]))


def terminated_poles(chain: Chain, K_e: float = 0.0, B_e: float = 0.0) -> np.ndarray:
    """Poles of the chain driven by v_m with the slave on the wall K_e, B_e (F_e = -K_e q_s -
    B_e v_s): the roots of the slave's characteristic quadratic.

    The human imposes v_m, so (with v_m = 0) the master's row gives F_h = -F_m and only the
    slave moves: F = G y with y = (0, q_s, 0, v_s, F_h, F_e) gives
        M_s s^2 + (B_s + B_e - c_v) s + (K_e - c_q) = 0,
    c = g1 - g1[5] (K_e, B_e) - kappa (g0 - g0[5] (K_e, B_e)), kappa = g1[4] / (1 + g0[4]),
    on the q_s, v_s columns. The roots are taken in closed form, so the real part of a lightly
    damped pair is exact however stiff the loop (the integrators' poles at s = 0, on the axis,
    are left out). K_e = B_e = 0 gives the poles of the open two-port h.
    """
    g0, g1 = chain.G
    kappa = g1[4] / (1.0 + g0[4])
    c_q = g1[1] - g1[5] * K_e - kappa * (g0[1] - g0[5] * K_e)
    c_v = g1[3] - g1[5] * B_e - kappa * (g0[3] - g0[5] * B_e)
    a, b, c = chain.M_s, chain.B_s + B_e - c_v, K_e - c_q
    disc = b * b - 4.0 * a * c
    if disc < 0:  # a pair: -b / 2a exactly
        re, im = -b / (2.0 * a), math.sqrt(-disc) / (2.0 * a)
        return np.array([complex(re, im), complex(re, -im)])
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))  # two real roots, no cancellation
    roots = [q / a, c / q] if q != 0 else [0.0, 0.0]
    return np.array(roots, dtype=complex)

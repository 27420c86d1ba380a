"""Continuous-time two-port of the chain master + controller + slave, from the same gain matrix
that drives the simulation (`telepass.controllers.gain_matrix`, with v = s q).

Power convention of eq. (4): F_h v_m + F_e v_s is power into the system. The hybrid matrix maps
(v_m, F_e) to (F_h, v_s), so that the chain is passive iff h(jw) + h(jw)^H >= 0 (and no poles in
the right half-plane). Frequency arrays first: matrices have shape (n_omega, 2, 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from telepass.controllers import gain_matrix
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


def _system(chain: Chain, s: np.ndarray):
    """A(s) u = B(s) x with u = (F_h, v_s, F_m, F_s), x = (v_m, F_e); eq. (1) and G y."""
    g0, g1 = chain.G
    n = s.shape[0]
    A = np.zeros((n, 4, 4), dtype=complex)
    B = np.zeros((n, 4, 2), dtype=complex)
    A[:, 0, 0] = 1.0  # F_h + F_m = (M_m s + B_m) v_m
    A[:, 0, 2] = 1.0
    B[:, 0, 0] = chain.M_m * s + chain.B_m
    A[:, 1, 1] = chain.M_s * s + chain.B_s  # (M_s s + B_s) v_s - F_s = F_e
    A[:, 1, 3] = -1.0
    B[:, 1, 1] = 1.0
    for row, g, col in ((2, g0, 2), (3, g1, 3)):  # F - G y = 0, with q = v / s
        A[:, row, col] = 1.0
        A[:, row, 0] = -g[4]
        A[:, row, 1] = -(g[1] / s + g[3])
        B[:, row, 0] = g[0] / s + g[2]
        B[:, row, 1] = g[5]
    return A, B


def hybrid(chain: Chain, omega: np.ndarray) -> np.ndarray:
    """Hybrid matrix h(jw), shape (n_omega, 2, 2): (F_h, v_s) = h (v_m, F_e)."""
    s = 1j * np.asarray(omega, dtype=float)
    A, B = _system(chain, s)
    return np.linalg.solve(A, B)[:, :2, :]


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
    """Finite poles of the chain driven by v_m with the slave on the wall K_e, B_e.

    The system A(s) u = B(s) v_m with F_e = -(K_e/s + B_e) v_s, times s, is the quadratic
    pencil A0 + A1 s + A2 s^2; its finite eigenvalues (linearised, scipy) are the poles.
    K_e = B_e = 0 gives the poles of the open two-port h.
    """
    g0, g1 = chain.G
    A0, A1, A2 = (np.zeros((4, 4)) for _ in range(3))
    A1[0, 0] = A1[0, 2] = 1.0
    A2[1, 1] = chain.M_s
    A1[1, 1] = chain.B_s + B_e
    A0[1, 1] = K_e
    A1[1, 3] = -1.0
    for row, g, col in ((2, g0, 2), (3, g1, 3)):
        A1[row, col] = 1.0
        A1[row, 0] = -g[4]
        A0[row, 1] = -g[1] + g[5] * K_e  # -G_qs - G_Fe K_e (F_e = -K_e q_s - B_e v_s)
        A1[row, 1] = -g[3] + g[5] * B_e
    eye, zero = np.eye(4), np.zeros((4, 4))
    L = np.block([[zero, eye], [-A0, -A1]])
    M = np.block([[eye, zero], [zero, A2]])
    eig = scipy.linalg.eigvals(L, M)
    return eig[np.isfinite(eig)]

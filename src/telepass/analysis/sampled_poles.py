"""Poles of the terminated chain as the kernel runs it: exact at the samples.

The devices (eq. 1) with their terminations are continuous and driven by held actuator forces,
so over one period they are the zero-order-hold discretisation x(k+1) = Phi x(k) + Gamma F(k)
(matrix exponential, exact). The controller computes F(k) = G y(k) from the measurements at
t_k; backward-difference velocities (q(k) - q(k-1)) / T add the previous positions as states.
The chain is stable iff every eigenvalue of the closed-loop matrix lies inside the unit circle;
they are returned as s = ln(z) / T (Re s < 0 inside), z = 0 left out, so the continuous
criteria's right-half-plane test applies unchanged.

Terminations: the wall F_e = -K_e q_s - B_e v_s, and either a human F_h = -k_h q_m - b_h v_m
(mass m_h added to the master's) or, with `human=None`, the master velocity imposed (v_m = 0:
the poles of the open two-port h, which is driven by v_m; F_h is then an output, and a gain
from F_h into the slave command is not part of this loop).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
import scipy.linalg

MASTER_STATES = (0, 1, 4)  # q_m, v_m, q_m(k-1)


class _Plant(NamedTuple):
    M_m: float
    B_m: float
    M_s: float
    B_s: float


def _continuous(chain, K_e: float, B_e: float, human) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of x = (q_m, v_m, q_s, v_s) under F = (F_m, F_s), terminations included."""
    m_h, b_h, k_h = human if human is not None else (0.0, 0.0, 0.0)
    M_m = chain.M_m + m_h
    A = np.zeros((4, 4))
    A[0, 1] = A[2, 3] = 1.0
    A[1, 0], A[1, 1] = -k_h / M_m, -(chain.B_m + b_h) / M_m
    A[3, 2], A[3, 3] = -K_e / chain.M_s, -(chain.B_s + B_e) / chain.M_s
    B = np.zeros((4, 2))
    B[1, 0], B[3, 1] = 1.0 / M_m, 1.0 / chain.M_s
    return A, B


def _measurements(K_e: float, B_e: float, human) -> np.ndarray:
    """C (6 x 4): y = (q_m, q_s, v_m, v_s, F_h, F_e) = C x with the true velocities."""
    _, b_h, k_h = human if human is not None else (0.0, 0.0, 0.0)
    C = np.zeros((6, 4))
    C[0, 0] = C[1, 2] = C[2, 1] = C[3, 3] = 1.0
    C[4, 0], C[4, 1] = -k_h, -b_h
    C[5, 2], C[5, 3] = -K_e, -B_e
    return C


@functools.lru_cache(maxsize=512)
def _zoh(M_m: float, B_m: float, M_s: float, B_s: float, T: float, K_e: float, B_e: float,
         human) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) of the devices and terminations over one period: it does not depend on the
    controller, so a search over the gains reuses it (callers must not modify the arrays)."""
    plant = _Plant(M_m, B_m, M_s, B_s)
    A, B = _continuous(plant, K_e, B_e, human)
    block = np.zeros((6, 6))
    block[:4, :4], block[:4, 4:] = A * T, B * T
    E = scipy.linalg.expm(block)
    return E[:4, :4], E[:4, 4:]


def closed_loop_matrix(chain, K_e: float = 0.0, B_e: float = 0.0, human=None) -> np.ndarray:
    """The one-period map of X = (q_m, v_m, q_s, v_s, q_m(k-1), q_s(k-1)) (sampled model)."""
    T = chain.T
    Phi, Gam = _zoh(chain.M_m, chain.B_m, chain.M_s, chain.B_s, T, float(K_e), float(B_e),
                    None if human is None else tuple(float(x) for x in human))
    C = _measurements(K_e, B_e, human)
    Cx, Cp = C.copy(), np.zeros((6, 2))
    if chain.backward_difference:  # v(k) = (q(k) - q(k-1)) / T
        Cx[2], Cx[3] = 0.0, 0.0
        Cx[2, 0] = Cx[3, 2] = 1.0 / T
        Cp[2, 0] = Cp[3, 1] = -1.0 / T
    K = chain.G @ Cx, chain.G @ Cp  # F(k) = K[0] x + K[1] p
    M = np.zeros((6, 6))
    M[:4, :4] = Phi + Gam @ K[0]
    M[:4, 4:] = Gam @ K[1]
    M[4, 0] = M[5, 2] = 1.0  # p(k+1) = (q_m(k), q_s(k))
    return M


def closed_loop_poles(chain, K_e: float = 0.0, B_e: float = 0.0, human=None) -> np.ndarray:
    """Poles of the terminated chain (s-plane; for the sampled model ln(z) / T, z != 0)."""
    if chain.T > 0:
        M = closed_loop_matrix(chain, K_e, B_e, human)
        if human is None:
            keep = [i for i in range(6) if i not in MASTER_STATES]
            M = M[np.ix_(keep, keep)]
        z = np.linalg.eigvals(M)
        z = z[np.abs(z) > 1e-300]
        return np.log(z.astype(complex)) / chain.T
    A, B = _continuous(chain, K_e, B_e, human)
    Acl = A + B @ chain.G @ _measurements(K_e, B_e, human)
    if human is None:
        Acl = Acl[2:, 2:]
    return np.linalg.eigvals(Acl)


def open_poles(chain, K_e: float = 0.0, B_e: float = 0.0) -> np.ndarray:
    """Poles of the chain driven by v_m with the slave on the wall (the open h for K_e = 0)."""
    return closed_loop_poles(chain, K_e, B_e, None)

"""Poles of the terminated chain as the kernel runs it: exact at the samples.

The devices (eq. 1) with their terminations are continuous and driven by held actuator forces,
so over one period they are the zero-order-hold discretisation x(k+1) = Phi x(k) + Gamma F(k)
(matrix exponential, exact). The controller computes F(k) = G y(k) from the measurements at
t_k; backward-difference velocities (q(k) - q(k-1)) / T add the previous positions as states.
The chain is stable iff every eigenvalue of the closed-loop matrix lies inside the unit circle;
they are returned as s = ln(z) / T (Re s < 0 inside), z = 0 left out, so the continuous
criteria's right-half-plane test applies unchanged.

Channel delays (`Chain.delay_samples`, D_f and D_b whole samples): the master's command uses
the slave's packet (q_s, v_s, F_e) of sample k - D_b and the slave's the master's (q_m, v_m, F_h)
of sample k - D_f, as in the kernel (`telepass.sim.loop`): each delayed packet is a shift register
of D packets in the state (3 D states per direction), so the closed loop stays exact at the
samples. In the continuous model a constant delay makes the characteristic equation
transcendental (infinitely many roots); its poles here are those of the delay replaced by a
cascade of first-order all-pass sections ((1 - s tau/2n) / (1 + s tau/2n))^n (the (1, 1) Pade
approximant of e^{-s tau/n}, n times), which converge to the rightmost roots as n grows
(`delay_sections`); the frequency-domain criteria use e^{-j w tau} itself.

Terminations: the wall F_e = -K_e q_s - B_e v_s, and either a human F_h = -k_h q_m - b_h v_m
(mass m_h added to the master's) or, with `human=None`, the master velocity imposed (v_m = 0:
the poles of the open two-port h, which is driven by v_m; F_h is then an output: the force
that holds the master still against its held command, F_h(k) = -F_m(k-1), a state when the
slave's command uses F_h, as the four-channel controller's C3 does).
"""

from __future__ import annotations

import dataclasses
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


MASTER_PACKET, SLAVE_PACKET = [0, 2, 4], [1, 3, 5]  # columns of y each site sends


def closed_loop_matrix(chain, K_e: float = 0.0, B_e: float = 0.0, human=None) -> np.ndarray:
    """The one-period map of X = (q_m, v_m, q_s, v_s, q_m(k-1), q_s(k-1)) (sampled model),
    followed, with channel delays, by the registers of the master's packets y_m(k-1) ..
    y_m(k-D_f) and of the slave's y_s(k-1) .. y_s(k-D_b) (3 values each)."""
    T = chain.T
    Phi, Gam = _zoh(chain.M_m, chain.B_m, chain.M_s, chain.B_s, T, float(K_e), float(B_e),
                    None if human is None else tuple(float(x) for x in human))
    C = _measurements(K_e, B_e, human)
    Cx, Cp = C.copy(), np.zeros((6, 2))
    if chain.backward_difference:  # v(k) = (q(k) - q(k-1)) / T
        Cx[2], Cx[3] = 0.0, 0.0
        Cx[2, 0] = Cx[3, 2] = 1.0 / T
        Cp[2, 0] = Cp[3, 1] = -1.0 / T
    D_f, D_b = chain.delay_samples
    if chain.ss is not None:
        if D_f or D_b:
            raise NotImplementedError("sampled poles of a state-space controller over a "
                                      "delayed channel")
        return _state_space_matrix(chain, Phi, Gam, Cx, Cp, human)
    if D_f == D_b == 0:
        K = chain.G @ Cx, chain.G @ Cp  # F(k) = K[0] x + K[1] p
        held = human is None and chain.G[1, 4] != 0.0
        n = 7 if held else 6
        M = np.zeros((n, n), dtype=K[0].dtype)  # complex gains: the z-domain tests
        M[:4, :4] = Phi + Gam @ K[0]
        M[:4, 4:6] = Gam @ K[1]
        M[4, 0] = M[5, 2] = 1.0  # p(k+1) = (q_m(k), q_s(k))
        if held:  # v_m imposed: F_h(k) = -F_m(k-1), the held command the master resists
            M[:4, 6] = -(Gam @ chain.G[:, 4])
            M[6, :4], M[6, 4:6], M[6, 6] = K[0][0], K[1][0], -chain.G[0, 4]
        return M
    return _delayed_matrix(chain.G, Phi, Gam, np.hstack([Cx, Cp]), D_f, D_b)


def _state_space_matrix(chain, Phi, Gam, Cx, Cp, human) -> np.ndarray:
    """`closed_loop_matrix` of a state-space controller: X = (x, p, xc) (and, with v_m imposed
    and F_h used, f = F_m(k-1), F_h(k) = -f): y(k) = Y X, F(k) = C xc + D y(k),
    xc(k+1) = A xc + B y(k). On the ideal channel both sites' copies of xc are equal, so one
    copy is the loop."""
    A, B, C, D = chain.ss
    n = len(A)
    held = human is None and (np.any(D[:, 4] != 0.0) or np.any(B[:, 4] != 0.0))
    size = 6 + n + (1 if held else 0)
    Y = np.zeros((6, size))
    Y[:, :4], Y[:, 4:6] = Cx, Cp
    if held:
        Y[4, :] = 0.0
        Y[4, -1] = -1.0
    F = D @ Y
    F[:, 6:6 + n] += C
    M = np.zeros((size, size))
    M[:4] = Phi @ np.eye(4, size) + Gam @ F
    M[4, 0] = M[5, 2] = 1.0
    M[6:6 + n] = B @ Y
    M[6:6 + n, 6:6 + n] += A
    if held:
        M[-1] = F[0]
    return M


def _delayed_matrix(G, Phi, Gam, Y, D_f: int, D_b: int) -> np.ndarray:
    """`closed_loop_matrix` with packet registers: Y (6 x 6) gives y(k) from (x, p); a site's
    command takes its own columns of G on y(k) and the other site's columns on the register
    holding that site's packet of D samples ago (y(k) itself for D = 0). Only the packet
    values the other site's command uses (nonzero gains) are registered: P-F keeps one value
    per sample and direction (F_e backward, q_m forward)."""
    lines = []  # (command row, columns of y used, delay)
    for row, other, D in ((0, SLAVE_PACKET, D_b), (1, MASTER_PACKET, D_f)):
        used = [c for c in other if G[row, c] != 0.0]
        lines.append((row, used, D if used else 0))
    n = 6 + sum(len(used) * D for _, used, D in lines)
    K = np.zeros((2, n))  # F(k) = K X
    M = np.zeros((n, n))
    o = 6
    for (row, used, D), own in zip(lines, (MASTER_PACKET, SLAVE_PACKET), strict=True):
        K[row, :6] += G[row, own] @ Y[own]
        if D == 0:
            K[row, :6] += G[row, used] @ Y[used]
            continue
        width = len(used)
        K[row, o + width * (D - 1):o + width * D] = G[row, used]
        M[o:o + width, :6] = Y[used]  # the register of lag 1 takes y(k)
        M[o + width:o + width * D, o:o + width * (D - 1)] = np.eye(width * (D - 1))  # shifts
        o += width * D
    M[:4, :4] = Phi
    M[:4] += Gam @ K
    M[4, 0] = M[5, 2] = 1.0  # p(k+1) = (q_m(k), q_s(k))
    return M


def register_states(chain) -> int:
    """States the packet registers add to the sampled closed loop (`_delayed_matrix`)."""
    D_f, D_b = chain.delay_samples
    G = chain.G
    return (D_b * sum(G[0, c] != 0.0 for c in SLAVE_PACKET)
            + D_f * sum(G[1, c] != 0.0 for c in MASTER_PACKET))


def closed_loop_poles(chain, K_e: float = 0.0, B_e: float = 0.0, human=None) -> np.ndarray:
    """Poles of the terminated chain (s-plane; for the sampled model ln(z) / T, z != 0).

    With `human=None` (v_m imposed) the master's states and the packet registers are left out:
    the master's command then only sets F_h, and the channel closes no loop unless the slave's
    command uses F_h, which no built-in controller does (refused with a delay).
    """
    delayed = chain.tau_f > 0 or chain.tau_b > 0
    if chain.ss is not None and chain.T == 0:
        # a discrete controller has no continuous poles: the continuous model takes the exact
        # sampled ones with the true velocity measured, as its h uses it
        chain = dataclasses.replace(chain, T=chain.T_c, backward_difference=False,
                                    tau_f=0.0, tau_b=0.0)
        if delayed:
            raise NotImplementedError("poles of a state-space controller over a delayed "
                                      "channel")
    if human is None and delayed and chain.G[1, 4] != 0.0:
        raise NotImplementedError("poles with v_m imposed, a channel delay and F_h in the "
                                  "slave's command")
    if chain.T > 0:
        M = closed_loop_matrix(chain, K_e, B_e, human)
        if human is None:
            keep = [i for i in range(M.shape[0]) if i not in MASTER_STATES]
            M = M[np.ix_(keep, keep)]
        z = np.linalg.eigvals(M)
        z = z[np.abs(z) > 1e-300]
        return np.log(z.astype(complex)) / chain.T
    A, B = _continuous(chain, K_e, B_e, human)
    C = _measurements(K_e, B_e, human)
    if human is None:
        Acl = A + B @ chain.G @ C
        return np.linalg.eigvals(Acl[2:, 2:])
    if not delayed:
        return np.linalg.eigvals(A + B @ chain.G @ C)
    return np.linalg.eigvals(_continuous_delayed(chain, A, B, C))


MAX_SECTIONS = 64  # all-pass sections per delayed signal
PHASE_TOLERANCE = 1e-3  # rad: the cascade's phase error at the chain's fastest rate


def delay_sections(tau: float, omega: float) -> int:
    """Sections n of the all-pass cascade for a delay tau, accurate up to `omega` (rad/s).

    The phase of ((1 - jx/2n) / (1 + jx/2n))^n is -2n arctan(x / 2n) = -x + x^3 / (12 n^2) + ...
    (x = w tau; Taylor series of arctan), so n = sqrt((w tau)^3 / (12 PHASE_TOLERANCE)) keeps
    the phase error below PHASE_TOLERANCE at `omega`; between 4 and MAX_SECTIONS.
    """
    x = omega * tau
    return int(min(MAX_SECTIONS, max(4, np.ceil(np.sqrt(x**3 / (12.0 * PHASE_TOLERANCE))))))


def allpass_cascade(tau: float, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(A, b, c, d) of n first-order all-pass sections in series, each (a - s) / (a + s) with
    a = 2n / tau: z' = A z + b u, y = c z + d u approximates y(t) = u(t - tau).

    One section: z' = -a z + a u, y = 2 z - u (its transfer is 2a / (s + a) - 1 = (a - s)/(a + s)).
    """
    a = 2.0 * n / tau
    A, b, c = np.zeros((n, n)), np.zeros(n), np.zeros(n)
    d = 1.0
    # the input of section i is u_i = c z + d u, the output of the sections before it
    for i in range(n):
        A[i] += a * c
        A[i, i] -= a
        b[i] = a * d
        c = 2.0 * np.eye(n)[i] - c
        d = -d
    return A, b, c, d


def _continuous_delayed(chain, A, B, C) -> np.ndarray:
    """Closed loop of the continuous model with a human on the master and the channel delays
    as all-pass cascades on (q_s, v_s) (backward) and (q_m, v_m) (forward): the packets'
    forces F_e, F_h are linear in them (`_measurements`)."""
    G = chain.G
    K_own = G[0, MASTER_PACKET] @ C[MASTER_PACKET], G[1, SLAVE_PACKET] @ C[SLAVE_PACKET]
    K_cross = G[0, SLAVE_PACKET] @ C[SLAVE_PACKET], G[1, MASTER_PACKET] @ C[MASTER_PACKET]
    fastest = np.max(np.abs(np.linalg.eigvals(A + B @ G @ C)))
    blocks = []  # (command row, plant state delayed, tau)
    for row, states, tau in ((0, (2, 3), chain.tau_b), (1, (0, 1), chain.tau_f)):
        for st in states:
            if K_cross[row][st] != 0.0:  # a signal no command uses needs no delay line
                blocks.append((row, st, tau))
    sizes = [delay_sections(tau, fastest) if tau > 0 else 0 for _, _, tau in blocks]
    n = 4 + sum(sizes)
    M = np.zeros((n, n))
    M[:4, :4] = A + B @ np.vstack(K_own)
    o = 4
    for (row, st, tau), size in zip(blocks, sizes, strict=True):
        gain = K_cross[row][st]
        if size == 0:
            M[:4, st] += B[:, row] * gain
            continue
        Ac, bc, cc, dc = allpass_cascade(tau, size)
        M[o:o + size, o:o + size] = Ac
        M[o:o + size, st] = bc
        M[:4, o:o + size] += np.outer(B[:, row], gain * cc)
        M[:4, st] += B[:, row] * gain * dc
        o += size
    return M


def open_poles(chain, K_e: float = 0.0, B_e: float = 0.0) -> np.ndarray:
    """Poles of the chain driven by v_m with the slave on the wall (the open h for K_e = 0)."""
    return closed_loop_poles(chain, K_e, B_e, None)

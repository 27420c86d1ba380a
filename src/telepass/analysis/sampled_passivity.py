"""Sampled-data passivity of each local position loop (Colgate and Schenkel 1997).

A device with physical damping b under a discrete virtual environment H(z) (force -H(z) q from
the sampled position, held by a zero-order hold over each period T) is passive iff

    b > (T/2) max_{0 < wT <= pi} Re{(1 - e^{-jwT}) H(e^{jwT})} / (1 - cos wT).

For a spring and a backward-difference damper, H = K + B (1 - z^-1) / T, the ratio is
K - B cos(wT), so the condition is b > K T / 2 + |B| (worst at Nyquist for B > 0). Here H is
read off the controller's gain matrix: the terms of a port's own command on its own position
and velocity (the slave PD at the slave; at the master only for position-position, lam mu Kp).
The condition assumes backward-difference velocities, as the kernel computes them by default.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize

from telepass.analysis.twoport import Chain

N_THETA = 2001  # grid over 0 < wT <= pi (both ends matter: the spring at 0, a damper at pi)
THETA_MIN = 1e-6  # rad: the w -> 0 limit is approached, the ratio is smooth there
PORTS = (("master", 0, 0, 2), ("slave", 1, 1, 3))  # command row, own q column, own v column


def local_loop(chain: Chain, port: str) -> tuple[float, float]:
    """(K, B) of the port's own loop: F = -(K q + B v) on its own position and velocity (a
    state-space controller: its gains at z = 1, `telepass.controllers.gains.static_gain`)."""
    _, row, q_col, v_col = next(p for p in PORTS if p[0] == port)
    return -float(chain.G[row, q_col]), -float(chain.G[row, v_col])


def _loop_ratio(chain: Chain, port: str, T: float):
    """theta -> the Colgate ratio of the port's own loop: `colgate_ratio` of (K, B) for a
    static controller; for a state-space one H(z) = -(K_q(z) + K_v(z) (1 - z^-1) / T) with
    K(z) its transfer (`telepass.controllers.gains.transfer`), through the same rotation."""
    K, B = local_loop(chain, port)
    if chain.ss is None:
        return lambda theta: colgate_ratio(theta, K, B, T)
    from telepass.controllers.gains import transfer

    _, row, q_col, v_col = next(p for p in PORTS if p[0] == port)

    def ratio(theta):
        half = 0.5 * theta
        rot = 1j * np.exp(-1j * half)
        Kz = transfer(chain.ss, np.exp(1j * theta))
        H = -(Kz[row, q_col] + Kz[row, v_col] * 2.0 * np.sin(half) * rot / T)
        return 0.5 * T * (rot * H).real / np.sin(half)
    return ratio


def colgate_ratio(theta: np.ndarray, K: float, B: float, T: float) -> np.ndarray:
    """(T/2) Re{(1 - e^{-j theta}) H(e^{j theta})} / (1 - cos theta), H = K + B (1 - z^-1)/T.

    With 1 - e^{-j theta} = 2j sin(theta/2) e^{-j theta/2} and 1 - cos theta = 2 sin^2(theta/2)
    this is (T/2) Re{j e^{-j theta/2} H} / sin(theta/2), free of cancellation as theta -> 0.
    """
    half = 0.5 * theta
    rot = 1j * np.exp(-1j * half)
    H = K + B * 2.0 * np.sin(half) * rot / T
    return 0.5 * T * (rot * H).real / np.sin(half)


def required_damping(K: float, B: float, T: float, ratio_of=None) -> tuple[float, float]:
    """(smallest passive physical damping, worst theta = wT) from the frequency form: the grid
    maximum over (0, pi], refined between the neighbours of the grid's best point.
    `ratio_of`: theta -> ratio, in place of `colgate_ratio` of (K, B)."""
    ratio_of = ratio_of or (lambda x: colgate_ratio(x, K, B, T))
    theta = np.linspace(THETA_MIN, math.pi, N_THETA)
    ratio = ratio_of(theta)
    i = int(np.argmax(ratio))
    best = (float(ratio[i]), float(theta[i]))
    lo, hi = theta[max(i - 1, 0)], theta[min(i + 1, N_THETA - 1)]
    res = scipy.optimize.minimize_scalar(lambda x: -float(ratio_of(np.array([x]))[0]),
                                         bounds=(lo, hi), method="bounded",
                                         options={"xatol": 1e-12})
    if -res.fun > best[0]:
        best = (float(-res.fun), float(res.x))
    return best


def sampled_passivity(chain: Chain, sample_rate: float) -> list[dict]:
    """One entry per port with a local position loop (the `design --json` `sampled_passivity`).

    margin = physical - required damping (Ns/m; > 0 passes); worst_frequency in Hz.
    """
    T = 1.0 / sample_rate
    damping = {"master": chain.B_m, "slave": chain.B_s}
    report = []
    for port, *_ in PORTS:
        K, B = local_loop(chain, port)
        ratio_of = _loop_ratio(chain, port, T)
        if (K == 0.0 and B == 0.0 and chain.ss is None) or not np.any(
                ratio_of(np.linspace(THETA_MIN, math.pi, N_THETA))):
            continue
        need, theta = required_damping(K, B, T, ratio_of)
        margin = damping[port] - need
        report.append({"port": port, "stiffness": K, "damping": B,
                       "required_damping": need, "physical_damping": damping[port],
                       "margin": margin, "worst_frequency": theta / (2.0 * math.pi * T),
                       "passive": bool(margin > 0.0)})
    return report

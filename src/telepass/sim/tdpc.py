"""Time Domain Passivity Control: the energy balance family (eq. 7-15) and the damper (eq. 16).

The presets and options that choose among these functions: `telepass.config.presets`.

Timing convention (also in the README): at sample k the positions q(k) are measured; the
actuator forces computed at sample k-1 were held (zero-order hold) over [t_{k-1}, t_k), so
the energy increment that belongs to period k is  dH(k) = -F(k-1) (q(k) - q(k-1))  (eq. 7).
H(k) includes period k; the damper force computed from H(k) is held over [t_k, t_{k+1}).
"""

from __future__ import annotations

from numba import njit

from telepass.config.presets import ALWAYS, WHEN_NEGATIVE
from telepass.sim.jit import JIT


@njit(**JIT)
def actuator_energy(F_held: float, dq: float) -> float:
    """Energy exchanged between controller and device in one period, eq. (7): -F_a dq_a."""
    return -F_held * dq


@njit(**JIT)
def kinetic_coenergy(M: float, v: float) -> float:
    """Kinetic co-energy of a device at one sample, eq. (11): M v^2 / 2."""
    return 0.5 * M * v * v


@njit(**JIT)
def viscous_dissipation(B: float, dq: float, T: float) -> float:
    """Energy dissipated by viscous friction in one period, eq. (12): B dq^2 / T."""
    return B * dq * dq / T


@njit(**JIT)
def balance_update(H, dH_m, dH_s, dK_m, dK_s, dR_m, dR_s, dynamics, diss_m, diss_s, scale):
    """The monitored balance after one period.

    eq. (8): H += dH_Im + dH_Is (standard);
    eq. (10): with device dynamics, each side adds its co-energy change dK and, by its
    dissipation mode, its dissipation dR: `ALWAYS`, or `WHEN_NEGATIVE` (only when the balance
    would otherwise be negative, Section V-B), or `NEVER`;
    eq. (15): the slave side is weighed by `scale` = lam/mu (1 without energy scaling).
    """
    master = dH_m
    slave = dH_s
    if dynamics:
        master += dK_m
        slave += dK_s
    if diss_m == ALWAYS:
        master += dR_m
    if diss_s == ALWAYS:
        slave += dR_s
    H_new = H + master + scale * slave
    if H_new < 0.0:
        if diss_m == WHEN_NEGATIVE:
            H_new += dR_m
        if diss_s == WHEN_NEGATIVE:
            H_new += scale * dR_s
    return H_new


@njit(**JIT)
def modulated_damping(H: float, alpha: float, d_max: float) -> float:
    """Damping of the modulated damper, eq. (16): d = -alpha H if H < 0, else 0; at most d_max.

    The damper force is F_pas = -d v_m.
    """
    if H >= 0.0:
        return 0.0
    d = -alpha * H
    return d if d < d_max else d_max

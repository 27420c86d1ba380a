"""The compiled sampled-data loop: controller and TDPC at the sample rate, RK4 plant between.

Data in, arrays out: the build step (`telepass.simulate`) turns a scenario into the flat numbers
below; nothing here touches a Python object. Sample k is at t_k = k / sample_rate (an integer
clock). At sample k: positions, true velocities, F_h and F_e are sampled; velocities for the
controller are backward differences (or the true ones); the balance takes the period
[t_{k-1}, t_k) into account (eq. 7, forces held from k-1); new commands and the damper force
are computed and held over [t_k, t_{k+1}).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from telepass.controllers import controller_forces
from telepass.models import device_acceleration, human_force, stiffness_at, wall_force
from telepass.tdpc import (
    actuator_energy,
    balance_update,
    kinetic_coenergy,
    modulated_damping,
    viscous_dissipation,
)

# Rows of the output array, one value per sample.
SIGNALS = ("q_m", "q_s", "v_m", "v_s", "F_h", "F_m", "F_s", "F_e", "F_pas", "H",
           "W_m", "W_s", "W_h", "W_e")
(Q_M, Q_S, V_M, V_S, F_H, F_M, F_S, F_E, F_PAS, H_ROW, W_M, W_S, W_H, W_E) = range(len(SIGNALS))
N_STATE = 8  # q_m, v_m, q_s, v_s, and the work of actuator m, actuator s, human, environment
VELOCITY_BACKWARD, VELOCITY_MEASURED = 0, 1
DIVERGENCE_LIMIT = 10.0  # m or m/s: a state beyond this is reported as diverged


@njit(cache=True)
def _derivative(t, x, dx, dev, human, wall, starts, stiffs, x_d, xdot_d, Fm_act, Fs_act):
    F_h = human_force(human[0], human[1], x_d, xdot_d, x[0], x[1])
    F_e = wall_force(wall[0], stiffness_at(starts, stiffs, t), wall[1], x[2], x[3])
    dx[0] = x[1]
    dx[1] = device_acceleration(dev[0], dev[1], x[1], F_h + Fm_act)
    dx[2] = x[3]
    dx[3] = device_acceleration(dev[2], dev[3], x[3], F_e + Fs_act)
    dx[4] = Fm_act * x[1]
    dx[5] = Fs_act * x[3]
    dx[6] = F_h * x[1]
    dx[7] = F_e * x[3]
    return F_h, F_e


@njit(cache=True)
def _rk4_period(k, T, n_sub, x, k1, k2, k3, k4, xt, dev, human, wall, starts, stiffs, sp, Fm,
                Fs):
    """Advance the plant state `x` in place over period k with held forces.

    `sp` holds the set-point and its rate at every half RK4 step (index k*2*n_sub + i).
    """
    h = T / n_sub
    for j in range(n_sub):
        i0 = (k * n_sub + j) * 2
        t = (k + j / n_sub) * T
        _derivative(t, x, k1, dev, human, wall, starts, stiffs, sp[0, i0], sp[1, i0], Fm, Fs)
        for i in range(N_STATE):
            xt[i] = x[i] + 0.5 * h * k1[i]
        _derivative(t + 0.5 * h, xt, k2, dev, human, wall, starts, stiffs, sp[0, i0 + 1],
                    sp[1, i0 + 1], Fm, Fs)
        for i in range(N_STATE):
            xt[i] = x[i] + 0.5 * h * k2[i]
        _derivative(t + 0.5 * h, xt, k3, dev, human, wall, starts, stiffs, sp[0, i0 + 1],
                    sp[1, i0 + 1], Fm, Fs)
        for i in range(N_STATE):
            xt[i] = x[i] + h * k3[i]
        _derivative(t + h, xt, k4, dev, human, wall, starts, stiffs, sp[0, i0 + 2],
                    sp[1, i0 + 2], Fm, Fs)
        for i in range(N_STATE):
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def run_kernel(dev, q0, human, sp, wall, starts, stiffs, G, tdpc, sample_rate, n_periods, n_sub,
               velocity_mode, out):
    """Simulate samples k = 0 .. n_periods into `out` (len(SIGNALS) x n_periods+1).

    dev = (M_m, B_m, M_s, B_s); q0 = (q_m, q_s) at rest; human = (K_h, B_h); sp = set-point
    and rate (2 x n_periods*2*n_sub+1) at t = i T / (2 n_sub); wall = (q_w, B_e);
    starts/stiffs = stiffness schedule;
    G = 2x6 controller gains; tdpc = `telepass.tdpc.kernel_parameters`.
    Returns the number of valid samples (less than n_periods+1 when the run diverged).
    """
    T = 1.0 / sample_rate
    x = np.zeros(N_STATE)
    x[0] = q0[0]
    x[2] = q0[1]
    k1 = np.zeros(N_STATE)
    k2 = np.zeros(N_STATE)
    k3 = np.zeros(N_STATE)
    k4 = np.zeros(N_STATE)
    xt = np.zeros(N_STATE)
    enabled = tdpc[0] != 0.0
    dynamics = tdpc[1] != 0.0
    diss_m = int(tdpc[2])
    diss_s = int(tdpc[3])
    scale, alpha, d_max = tdpc[4], tdpc[5], tdpc[6]
    M_m, B_m, M_s, B_s = dev[0], dev[1], dev[2], dev[3]

    H = 0.0
    q_m_prev, q_s_prev = x[0], x[2]
    vm_prev, vs_prev = 0.0, 0.0  # velocity estimates at k-1 (at rest before the run)
    Fm_held, Fs_held = 0.0, 0.0  # actuator forces held over the previous period
    for k in range(n_periods + 1):
        t = k / sample_rate
        q_m, v_m, q_s, v_s = x[0], x[1], x[2], x[3]
        if not (math.isfinite(q_m) and math.isfinite(q_s) and math.isfinite(v_m)
                and math.isfinite(v_s)) or max(abs(q_m), abs(q_s), abs(v_m),
                                               abs(v_s)) > DIVERGENCE_LIMIT:
            return k
        i_sp = k * 2 * n_sub
        F_h, F_e = _derivative(t, x, k1, dev, human, wall, starts, stiffs, sp[0, i_sp],
                               sp[1, i_sp], 0.0, 0.0)
        if velocity_mode == VELOCITY_MEASURED or k == 0:
            vm_est = v_m if velocity_mode == VELOCITY_MEASURED else 0.0
            vs_est = v_s if velocity_mode == VELOCITY_MEASURED else 0.0
        else:
            vm_est = (q_m - q_m_prev) * sample_rate
            vs_est = (q_s - q_s_prev) * sample_rate

        if enabled and k > 0:
            dq_m = q_m - q_m_prev
            dq_s = q_s - q_s_prev
            H = balance_update(
                H,
                actuator_energy(Fm_held, dq_m),
                actuator_energy(Fs_held, dq_s),
                kinetic_coenergy(M_m, vm_est) - kinetic_coenergy(M_m, vm_prev),
                kinetic_coenergy(M_s, vs_est) - kinetic_coenergy(M_s, vs_prev),
                viscous_dissipation(B_m, dq_m, T),
                viscous_dissipation(B_s, dq_s, T),
                dynamics, diss_m, diss_s, scale,
            )
        F_m, F_s = controller_forces(G, q_m, q_s, vm_est, vs_est, F_h, F_e)
        F_pas = -modulated_damping(H, alpha, d_max) * vm_est if enabled else 0.0

        out[Q_M, k] = q_m
        out[Q_S, k] = q_s
        out[V_M, k] = v_m
        out[V_S, k] = v_s
        out[F_H, k] = F_h
        out[F_M, k] = F_m
        out[F_S, k] = F_s
        out[F_E, k] = F_e
        out[F_PAS, k] = F_pas
        out[H_ROW, k] = H
        out[W_M, k] = x[4]
        out[W_S, k] = x[5]
        out[W_H, k] = x[6]
        out[W_E, k] = x[7]

        q_m_prev, q_s_prev = q_m, q_s
        vm_prev, vs_prev = vm_est, vs_est
        Fm_held, Fs_held = F_m + F_pas, F_s
        if k < n_periods:
            _rk4_period(k, T, n_sub, x, k1, k2, k3, k4, xt, dev, human, wall, starts, stiffs,
                        sp, Fm_held, Fs_held)
    return n_periods + 1

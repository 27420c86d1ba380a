"""The compiled sampled-data loop: controller and TDPC at the sample rate, RK4 plant between.

Data in, arrays out: the build step (`telepass.simulate`) turns a scenario into the flat numbers
below; nothing here touches a Python object. Sample k is at t_k = k / sample_rate (an integer
clock). At sample k: positions (through the encoders: quantised if a resolution is set), true
velocities, F_h and F_e (through the force sensors: with bias and noise if set) are sampled;
velocities for the controller are backward differences of the measured positions (or the true
velocities); the balance takes the period [t_{k-1}, t_k) into account (eq. 7, with the forces
applied from k-1); new commands and the damper forces are computed, saturated at the actuator
limit if one is set, and held over [t_k, t_{k+1}). The output rows are the physical (true)
positions and forces; F_m and F_s are the controller's commands before saturation.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from telepass.controllers import controller_forces
from telepass.models import device_acceleration, human_force, stiffness_at, wall_force
from telepass.setpoints import setpoint_stage
from telepass.tdpc import (
    actuator_energy,
    balance_update,
    kinetic_coenergy,
    modulated_damping,
    viscous_dissipation,
)

# Rows of the output array, one value per sample.
SIGNALS = ("q_m", "q_s", "v_m", "v_s", "F_h", "F_m", "F_s", "F_e", "F_pas", "F_pas_s", "H",
           "W_m", "W_s", "W_h", "W_e")
(Q_M, Q_S, V_M, V_S, F_H, F_M, F_S, F_E, F_PAS, F_PAS_S, H_ROW, W_M, W_S, W_H,
 W_E) = range(len(SIGNALS))
N_STATE = 8  # q_m, v_m, q_s, v_s, and the work of actuator m, actuator s, human, environment
VELOCITY_BACKWARD, VELOCITY_MEASURED = 0, 1
DIVERGENCE_LIMIT = 10.0  # m or m/s: a state beyond this is reported as diverged


@njit(cache=True, inline="always")
def _port_forces(t, q_m, v_m, q_s, v_s, human, wall, starts, stiffs, x_d, xdot_d):
    """F_h on the master and F_e on the slave at time t."""
    F_h = human_force(human[0], human[1], x_d, xdot_d, q_m, v_m)
    F_e = wall_force(wall[0], stiffness_at(starts, stiffs, t), wall[1], q_s, v_s)
    return F_h, F_e


@njit(cache=True, inline="always")
def _rates(t, q_m, v_m, q_s, v_s, dev, human, wall, starts, stiffs, x_d, xdot_d, Fm, Fs):
    """Accelerations (eq. 1) and the powers of actuator m, actuator s, human, environment."""
    F_h, F_e = _port_forces(t, q_m, v_m, q_s, v_s, human, wall, starts, stiffs, x_d, xdot_d)
    a_m = device_acceleration(dev[0], dev[1], v_m, F_h + Fm)
    a_s = device_acceleration(dev[2], dev[3], v_s, F_e + Fs)
    return a_m, a_s, Fm * v_m, Fs * v_s, F_h * v_m, F_e * v_s


@njit(cache=True)
def _rk4_period(k, T, n_sub, x, dev, human, wall, starts, stiffs, sp, sample_rate, x_d, xdot_d,
                Fm, Fs):
    """Advance the plant state `x` in place over period k with held forces.

    The set-point is taken at every half RK4 step, stage i = k*2*n_sub + ... (`setpoint_stage`);
    (x_d, xdot_d) is its value at the start of the period; returns its value at the end (the
    next sample's), so a computed set-point is evaluated once per stage. The state lives in
    scalars inside the period (registers, not memory): 2.3x faster.
    """
    h = T / n_sub
    c = h / 6.0
    q_m, v_m, q_s, v_s, W_m, W_s, W_h, W_e = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
    for j in range(n_sub):
        i0 = (k * n_sub + j) * 2
        t = (k + j / n_sub) * T
        xd_mid, xdotd_mid = setpoint_stage(sp, human, i0 + 1, n_sub, sample_rate)
        xd_end, xdotd_end = setpoint_stage(sp, human, i0 + 2, n_sub, sample_rate)
        a1m, a1s, p1m, p1s, p1h, p1e = _rates(t, q_m, v_m, q_s, v_s, dev, human, wall, starts,
                                              stiffs, x_d, xdot_d, Fm, Fs)
        qm2, vm2 = q_m + 0.5 * h * v_m, v_m + 0.5 * h * a1m
        qs2, vs2 = q_s + 0.5 * h * v_s, v_s + 0.5 * h * a1s
        a2m, a2s, p2m, p2s, p2h, p2e = _rates(t + 0.5 * h, qm2, vm2, qs2, vs2, dev, human, wall,
                                              starts, stiffs, xd_mid, xdotd_mid, Fm, Fs)
        qm3, vm3 = q_m + 0.5 * h * vm2, v_m + 0.5 * h * a2m
        qs3, vs3 = q_s + 0.5 * h * vs2, v_s + 0.5 * h * a2s
        a3m, a3s, p3m, p3s, p3h, p3e = _rates(t + 0.5 * h, qm3, vm3, qs3, vs3, dev, human, wall,
                                              starts, stiffs, xd_mid, xdotd_mid, Fm, Fs)
        qm4, vm4 = q_m + h * vm3, v_m + h * a3m
        qs4, vs4 = q_s + h * vs3, v_s + h * a3s
        a4m, a4s, p4m, p4s, p4h, p4e = _rates(t + h, qm4, vm4, qs4, vs4, dev, human, wall, starts,
                                              stiffs, xd_end, xdotd_end, Fm, Fs)
        q_m += c * (v_m + 2.0 * vm2 + 2.0 * vm3 + vm4)
        v_m += c * (a1m + 2.0 * a2m + 2.0 * a3m + a4m)
        q_s += c * (v_s + 2.0 * vs2 + 2.0 * vs3 + vs4)
        v_s += c * (a1s + 2.0 * a2s + 2.0 * a3s + a4s)
        W_m += c * (p1m + 2.0 * p2m + 2.0 * p3m + p4m)
        W_s += c * (p1s + 2.0 * p2s + 2.0 * p3s + p4s)
        W_h += c * (p1h + 2.0 * p2h + 2.0 * p3h + p4h)
        W_e += c * (p1e + 2.0 * p2e + 2.0 * p3e + p4e)
        x_d, xdot_d = xd_end, xdotd_end
    x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7] = q_m, v_m, q_s, v_s, W_m, W_s, W_h, W_e
    return x_d, xdot_d


@njit(cache=True, inline="always")
def _quantise(q, resolution):
    """An encoder reading: q rounded to the nearest multiple of `resolution` (0: exact)."""
    return resolution * np.round(q / resolution) if resolution > 0.0 else q


@njit(cache=True, inline="always")
def _saturate(F, max_force):
    return max(-max_force, min(max_force, F))


@njit(cache=True)
def run_kernel(dev, q0, human, sp, wall, starts, stiffs, G, tdpc, hardware, noise,
               sample_rate, n_periods, n_sub, velocity_mode, out):
    """Simulate samples k = 0 .. n_periods into `out` (len(SIGNALS) x n_periods+1).

    dev = (M_m, B_m, M_s, B_s); q0 = (q_m, q_s) at rest; human = (K_h, B_h, *the set-point's
    `telepass.setpoints.setpoint_parameters`); sp = set-point and rate (2 x
    n_periods*2*n_sub+1) at t = i T / (2 n_sub), or None to compute them from `human` (a
    separate compilation, the same numbers bit for bit); wall = (q_w, B_e); starts/stiffs =
    stiffness schedule; G = 2x6 controller gains;
    tdpc = `telepass.tdpc.kernel_parameters`; hardware = (encoder resolution, force-sensor
    bias, actuator force limit); noise = force-sensor noise on (F_h, F_e) per sample, shape
    (2, n_periods+1), or (2, 0) for none.
    Returns the number of valid samples (less than n_periods+1 when the run diverged).
    """
    T = 1.0 / sample_rate
    x = np.zeros(N_STATE)
    x[0] = q0[0]
    x[2] = q0[1]
    enabled = tdpc[0] != 0.0
    dynamics = tdpc[1] != 0.0
    diss_m = int(tdpc[2])
    diss_s = int(tdpc[3])
    scale, alpha, d_max_m, d_max_s = tdpc[4], tdpc[5], tdpc[6], tdpc[7]
    slave_damper = tdpc[8] != 0.0
    resolution, bias, max_force = hardware[0], hardware[1], hardware[2]
    noisy = noise.shape[1] > 0
    M_m, B_m, M_s, B_s = dev[0], dev[1], dev[2], dev[3]

    x_d, xdot_d = setpoint_stage(sp, human, 0, n_sub, sample_rate)
    H = 0.0
    q_m_prev, q_s_prev = _quantise(x[0], resolution), _quantise(x[2], resolution)
    vm_prev, vs_prev = 0.0, 0.0  # velocity estimates at k-1 (at rest before the run)
    Fm_held, Fs_held = 0.0, 0.0  # actuator forces applied over the previous period
    for k in range(n_periods + 1):
        t = k / sample_rate
        q_m, v_m, q_s, v_s = x[0], x[1], x[2], x[3]
        if not (math.isfinite(q_m) and math.isfinite(q_s) and math.isfinite(v_m)
                and math.isfinite(v_s)) or max(abs(q_m), abs(q_s), abs(v_m),
                                               abs(v_s)) > DIVERGENCE_LIMIT:
            return k
        F_h, F_e = _port_forces(t, q_m, v_m, q_s, v_s, human, wall, starts, stiffs, x_d,
                                xdot_d)
        # What the controller measures: encoder readings and force-sensor readings.
        qm_meas, qs_meas = _quantise(q_m, resolution), _quantise(q_s, resolution)
        Fh_meas, Fe_meas = F_h + bias, F_e + bias
        if noisy:
            Fh_meas += noise[0, k]
            Fe_meas += noise[1, k]
        if velocity_mode == VELOCITY_MEASURED or k == 0:
            vm_est = v_m if velocity_mode == VELOCITY_MEASURED else 0.0
            vs_est = v_s if velocity_mode == VELOCITY_MEASURED else 0.0
        else:
            vm_est = (qm_meas - q_m_prev) * sample_rate
            vs_est = (qs_meas - q_s_prev) * sample_rate

        if enabled and k > 0:
            dq_m = qm_meas - q_m_prev
            dq_s = qs_meas - q_s_prev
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
        F_m, F_s = controller_forces(G, qm_meas, qs_meas, vm_est, vs_est, Fh_meas, Fe_meas)
        F_pas = -modulated_damping(H, alpha, d_max_m) * vm_est if enabled else 0.0
        F_pas_s = (-modulated_damping(H, alpha, d_max_s) * vs_est
                   if enabled and slave_damper else 0.0)

        out[Q_M, k] = q_m
        out[Q_S, k] = q_s
        out[V_M, k] = v_m
        out[V_S, k] = v_s
        out[F_H, k] = F_h
        out[F_M, k] = F_m
        out[F_S, k] = F_s
        out[F_E, k] = F_e
        out[F_PAS, k] = F_pas
        out[F_PAS_S, k] = F_pas_s
        out[H_ROW, k] = H
        out[W_M, k] = x[4]
        out[W_S, k] = x[5]
        out[W_H, k] = x[6]
        out[W_E, k] = x[7]

        q_m_prev, q_s_prev = qm_meas, qs_meas
        vm_prev, vs_prev = vm_est, vs_est
        # The TDPC books the force the actuator really applies (after saturation).
        Fm_held = _saturate(F_m + F_pas, max_force)
        Fs_held = _saturate(F_s + F_pas_s, max_force)
        if k < n_periods:
            x_d, xdot_d = _rk4_period(k, T, n_sub, x, dev, human, wall, starts, stiffs, sp,
                                      sample_rate, x_d, xdot_d, Fm_held, Fs_held)
    return n_periods + 1

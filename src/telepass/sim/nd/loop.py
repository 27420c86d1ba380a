"""The compiled n-DOF run: `telepass.sim.loop.run_sites`'s sample, on vectors.

Per sample k: the plant's port forces (3-vectors, `telepass.sim.nd.plant`), both sites'
`sense_nd`, the channel (the 1-DOF tables index `PacketND`s; a skipped packet's dH, dK, dR
add per energy channel), both sites' `command_nd`, the signals, RK4 over the period with the
held forces. The output rows are `telepass.sim.signals_nd.signal_names(dof, per_axis)`: the
31 1-DOF signals first (a vector as its component along the paper wall's normal n . u, an
energy as the sum of its channels: under `total` channel 0 alone, the others being exactly
0), then each vector per axis and, under per-axis energy, each per-axis energy per axis.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from telepass.sim.jit import JIT
from telepass.sim.nd.plant import (
    N_STATE_ND,
    X_ND,
    diverged_nd,
    port_forces_nd,
    read_state_nd,
    rk4_period_nd,
    setpoint_stage_nd,
)
from telepass.sim.nd.records import PacketND
from telepass.sim.nd.sites import command_nd, sense_nd
from telepass.sim.nd.vec import ZERO, dot
from telepass.sim.records import columns, reader, replacer, width, writer
from telepass.sim.signals import (
    E_IN_M,
    E_IN_S,
    E_OUT_M,
    E_OUT_S,
    F_E,
    F_H,
    F_M,
    F_PAS,
    F_PAS_S,
    F_S,
    H_ROW,
    MARGIN_M,
    MARGIN_S,
    OPERATOR_ENERGY,
    Q_M,
    Q_S,
    RECEIVED_M,
    RECEIVED_S,
    SENT_M,
    SENT_S,
    SIGNALS,
    SPILLED,
    TANK_M,
    TANK_S,
    UNPAID_M,
    UNPAID_S,
    V_M,
    V_S,
    W_E,
    W_H,
    W_M,
    W_S,
)
from telepass.sim.signals_nd import PER_AXIS_ENERGY, VECTOR

PACKET_ND_FIELDS = width(PacketND)
PACKET_ND = columns(PacketND)
_store = writer(PacketND)
_packet = reader(PacketND, inline=True)
_booked = replacer(PacketND, ("dH", "dK", "dR"))
_FIRST_AXIS_ROW = len(SIGNALS)  # the row of q_m_x


@njit(**JIT, inline="always")
def _sum3(u):
    return u[0] + u[1] + u[2]


@njit(**JIT, inline="always")
def _skipped(packets, first, last, column):
    """The per-channel sums of `column`'s 3 entries over packets first .. last."""
    a = b = c = 0.0
    for j in range(first, last + 1):
        a += packets[j, column]
        b += packets[j, column + 1]
        c += packets[j, column + 2]
    return a, b, c


@njit(**JIT, inline="always")
def _held_nd(packets, index, previous, initial):
    """`telepass.sim.loop._held` on `PacketND` rows: the skipped packets' energies add per
    channel; E_in, E_need, E_sent are the newest packet's (already cumulative)."""
    if index < previous:
        index = previous
    if index < 0:
        return initial, index
    row = packets[index]
    if index == previous:
        return _booked(_packet(row), ZERO, ZERO, ZERO), index
    if index == previous + 1:
        return _packet(row), index
    first = max(previous + 1, 0)
    return _booked(_packet(row), _skipped(packets, first, index, PACKET_ND.dH),
                   _skipped(packets, first, index, PACKET_ND.dK),
                   _skipped(packets, first, index, PACKET_ND.dR)), index


@njit(**JIT, inline="always")
def _axes(out, row, k, u, dof):
    """u's first `dof` components into rows row .. row + dof - 1; the next free row."""
    for i in range(dof):
        out[row + i, k] = u[i]
    return row + dof


@njit(**JIT)
def run_sites_nd(master, slave, m_state, s_state, m_initial, s_initial, plant, sp, noise,
                 received_f, received_b, n_periods, n_sub, out):
    """Simulate samples k = 0 .. n_periods into `out` (`signal_names(dof, per_axis)` rows x
    n_periods+1); the arguments as `telepass.sim.loop.run_sites`'s, on their n-DOF records
    (`sim.nd.sites.SiteParamsND` / `SiteStateND` / `PacketND`, `sim.nd.plant.PlantND`, the
    `setpoint_table_nd`), `noise` (2, N_AXES, n_periods+1) or (2, N_AXES, 0).
    Returns the number of valid samples (less than n_periods+1 when the run diverged)."""
    T = 1.0 / master.sample_rate
    dof, per_axis = master.dof, master.per_axis
    n = plant.wall_normal
    x = np.zeros(N_STATE_ND)
    for i in range(3):
        x[X_ND.q_m + i] = plant.q_m0[i]
        x[X_ND.q_s + i] = plant.q_s0[i]
    ideal = received_f.shape[0] == 0
    packets_m = np.zeros((0 if ideal else n_periods + 1, PACKET_ND_FIELDS))
    packets_s = np.zeros((0 if ideal else n_periods + 1, PACKET_ND_FIELDS))
    held_m, held_s = -1, -1
    noisy = noise.shape[2] > 0
    for k in range(n_periods + 1):
        t = k / master.sample_rate
        if diverged_nd(x):
            return k
        st = read_state_nd(x)
        xd, xdotd = setpoint_stage_nd(sp, 2 * k * n_sub)
        F_h, F_e = port_forces_nd(t, st.q_m, st.v_m, st.q_s, st.v_s, plant, xd, xdotd)
        noise_m = (noise[0, 0, k], noise[0, 1, k], noise[0, 2, k]) if noisy else ZERO
        noise_s = (noise[1, 0, k], noise[1, 1, k], noise[1, 2, k]) if noisy else ZERO
        own_m = sense_nd(master, m_state, st.q_m, st.v_m, F_h, noise_m)
        own_s = sense_nd(slave, s_state, st.q_s, st.v_s, F_e, noise_s)
        if ideal:
            from_s, from_m = own_s, own_m
        else:
            _store(packets_m[k], own_m)
            _store(packets_s[k], own_s)
            from_s, held_m = _held_nd(packets_s, received_b[k], held_m, s_initial)
            from_m, held_s = _held_nd(packets_m, received_f[k], held_s, m_initial)
        m_state, F_m, F_pas = command_nd(master, m_state, own_m, from_s)
        s_state, F_s, F_pas_s = command_nd(slave, s_state, own_s, from_m)

        out[Q_M, k] = dot(n, st.q_m)
        out[Q_S, k] = dot(n, st.q_s)
        out[V_M, k] = dot(n, st.v_m)
        out[V_S, k] = dot(n, st.v_s)
        out[F_H, k] = dot(n, F_h)
        out[F_M, k] = dot(n, F_m)
        out[F_S, k] = dot(n, F_s)
        out[F_E, k] = dot(n, F_e)
        out[F_PAS, k] = dot(n, F_pas)
        out[F_PAS_S, k] = dot(n, F_pas_s)
        out[H_ROW, k] = _sum3(m_state.H)
        out[W_M, k] = st.W_m
        out[W_S, k] = st.W_s
        out[W_H, k] = st.W_h
        out[W_E, k] = st.W_e
        out[E_IN_M, k] = _sum3(m_state.E_in)
        out[E_OUT_M, k] = _sum3(m_state.E_out)
        out[MARGIN_M, k] = _sum3(m_state.margin)
        out[UNPAID_M, k] = _sum3(m_state.unpaid)
        out[E_IN_S, k] = _sum3(s_state.E_in)
        out[E_OUT_S, k] = _sum3(s_state.E_out)
        out[MARGIN_S, k] = _sum3(s_state.margin)
        out[UNPAID_S, k] = _sum3(s_state.unpaid)
        out[TANK_M, k] = _sum3(m_state.tank)
        out[TANK_S, k] = _sum3(s_state.tank)
        out[SENT_M, k] = _sum3(m_state.sent)
        out[SENT_S, k] = _sum3(s_state.sent)
        out[RECEIVED_M, k] = _sum3(m_state.got)
        out[RECEIVED_S, k] = _sum3(s_state.got)
        out[SPILLED, k] = _sum3(m_state.spilled) + _sum3(s_state.spilled)
        out[OPERATOR_ENERGY, k] = _sum3(m_state.drawn)
        # the per-axis rows, in `signals_nd.axis_names` order (VECTOR, then PER_AXIS_ENERGY)
        r = _axes(out, _FIRST_AXIS_ROW, k, st.q_m, dof)
        r = _axes(out, r, k, st.q_s, dof)
        r = _axes(out, r, k, st.v_m, dof)
        r = _axes(out, r, k, st.v_s, dof)
        r = _axes(out, r, k, F_h, dof)
        r = _axes(out, r, k, F_m, dof)
        r = _axes(out, r, k, F_s, dof)
        r = _axes(out, r, k, F_e, dof)
        r = _axes(out, r, k, F_pas, dof)
        r = _axes(out, r, k, F_pas_s, dof)
        if per_axis:
            r = _axes(out, r, k, m_state.H, dof)
            r = _axes(out, r, k, m_state.E_in, dof)
            r = _axes(out, r, k, m_state.E_out, dof)
            r = _axes(out, r, k, m_state.margin, dof)
            r = _axes(out, r, k, m_state.unpaid, dof)
            r = _axes(out, r, k, s_state.E_in, dof)
            r = _axes(out, r, k, s_state.E_out, dof)
            r = _axes(out, r, k, s_state.margin, dof)
            r = _axes(out, r, k, s_state.unpaid, dof)
            r = _axes(out, r, k, m_state.tank, dof)
            r = _axes(out, r, k, s_state.tank, dof)
        if k < n_periods:
            rk4_period_nd(k, T, n_sub, x, plant, sp, m_state.F_held, s_state.F_held)
    return n_periods + 1


# the loop writes the rows in this order: keep it in step with `signals_nd.axis_names`
assert VECTOR == ("q_m", "q_s", "v_m", "v_s", "F_h", "F_m", "F_s", "F_e", "F_pas", "F_pas_s")
assert PER_AXIS_ENERGY == ("H", "E_in_m", "E_out_m", "margin_m", "unpaid_m", "E_in_s",
                           "E_out_s", "margin_s", "unpaid_s", "tank_m", "tank_s")

"""The two sites of an n-DOF run: the 1-DOF sites' two phases (`telepass.sim.sites`) on vectors.

`sense_nd` and `command_nd` are the phases of `telepass.sim.sites.sense` / `command` for a
site whose q, v, F are 3-vectors (nd-spec.md "Sites"); `tdpc.energy` chooses the observers:

- "per-axis": axis i is a 1-DOF site of its own. Its `SiteParams` (mass M_ii, damping B_i,
  the diagonal gains of axis i, its encoder, limit and sensitivity) and its `SiteState` (the
  i-th component of every `SiteStateND` field) are made here, and the 1-DOF `sense` and
  `command` run on them, then their results are joined again. Axes beyond `dof` are not run
  (they stay at rest, their channels 0). A norm limit on the actuator (`max_force_norm`)
  acts on the joined force: the held force each axis books next is the one the actuator held.
- "total": one observer per port on the vector port power, booked in energy channel 0
  (channels 1 and 2 stay exactly 0): dH = -F_held . dq, dK the change of v^T M v / 2, dR the
  sum of the axes' friction; the single balance and the port observer are the 1-DOF
  functions on channel 0, the dampers act along the velocity estimate, and the per-port and
  two-layer cuts are the vector forms of `telepass.sim.nd.vector_ports` (a force is only
  scaled towards 0 along its own direction).

The controller is the site's 3 rows of the (6 x 18) gain matrix
(`telepass.controllers.gains_nd`), each block's product summed x, y, z, the blocks summed in
the 1-DOF order, so that a scenario moving along x alone gives the 1-DOF site's numbers bit
for bit on x (every other term is an exact 0). State-space controllers are refused for
dof > 1 (`telepass.sim.nd.build`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit

from telepass.config.presets import NEVER
from telepass.sim.jit import JIT
from telepass.sim.nd import N_AXES
from telepass.sim.nd.records import PacketND
from telepass.sim.nd.vec import ZERO, add, dot, matvec, mul, saturate_nd, scale, sub
from telepass.sim.nd.vector_ports import (
    closing_energy_nd,
    drift_energy_nd,
    master_force_nd,
    prediction_error_nd,
    slave_correction_nd,
    tank_force_nd,
)
from telepass.sim.ports import (
    harvest_balance,
    observe,
    predicted_velocity,
    refused_outstanding,
    spendable,
    split,
)
from telepass.sim.records import Vec, maker, reader, replacer, to_row
from telepass.sim.sites import Packet, SiteParams, SiteState, command, quantise, sense
from telepass.sim.tanks import fill, lacking, need, tank_level_damping, transfer
from telepass.sim.tdpc import (
    actuator_energy,
    balance_update,
    kinetic_coenergy,
    modulated_damping,
    viscous_dissipation,
)

GAINS = N_AXES * 6 * N_AXES  # a site's 3 rows of the 6 x 18 gain matrix


class SiteParamsND(NamedTuple):
    """One n-DOF site: the fields of `SiteParams`, per axis where a device or gain has axes."""

    is_master: bool
    per_axis: bool  # tdpc.energy = "per-axis": each axis runs the 1-DOF site
    dof: int  # axes that move (2 or 3)
    sample_rate: float  # Hz
    mass: Vec[N_AXES]  # kg, the diagonal of the device's inertia
    inertia: Vec[N_AXES * N_AXES]  # kg, the inertia M (row-major), for v^T M v / 2
    full: bool  # M has off-diagonal entries
    damping: Vec[N_AXES]  # Ns/m, per axis
    resolution: Vec[N_AXES]  # m, encoder step per axis (0: exact)
    bias: float  # N, force-sensor bias on every axis
    noisy: bool
    max_force: Vec[N_AXES]  # N, per-axis actuator limit (inf: none)
    max_force_norm: float  # N, limit on |F| (inf: none)
    velocity_measured: bool
    gains: Vec[GAINS]  # the site's rows (x, y, z) of the 6 x 18 gain matrix, row-major
    axis_gains: Vec[6 * N_AXES]  # axis i's 1-DOF row (the diagonal of each block) at 6 i
    tdpc: bool
    dynamics: bool
    diss_m: int
    diss_s: int
    scale: float  # eq. (15)
    alpha: float  # eq. (16)
    max_damping: float  # Ns/m
    damper: bool
    per_port: bool
    drift_gain: float  # 1/s
    sensitivity: Vec[N_AXES]  # N s/m, per-axis slave sensitivity (the diagonal of S)
    S: Vec[N_AXES * N_AXES]  # N s/m, the slave rows' sensitivity G_s,qm T + G_s,vm (total)
    S_inv: Vec[N_AXES * N_AXES]  # m/(N s), its inverse (on the dof axes)
    reach: Vec[N_AXES * N_AXES]  # s/kg, R = 0.5 T M^-1 (diagonal: 0.5 T / M_ii)
    harvest_mass: float  # kg, the mass of `ports.harvest_balance`'s cap (total)
    rx_scale: float
    ahead: Vec[N_AXES]  # Ns/m, per-port master: `ports.harvest_ahead` per axis
    two_layer: bool
    tank_floor: float
    tank_desired: float
    tank_max: float
    transfer_share: float
    tank_damping: float


class SiteStateND(NamedTuple):
    """`SiteState` with every field per axis (vectors) or per energy channel (energies);
    no state-space controller state. Defaults: at rest."""

    q_prev: Vec[N_AXES]  # m
    first: bool
    v_prev: Vec[N_AXES] = (0.0,) * N_AXES  # m/s
    F_held: Vec[N_AXES] = (0.0,) * N_AXES  # N
    H: Vec[N_AXES] = (0.0,) * N_AXES  # J, per channel (total: channel 0)
    E_in: Vec[N_AXES] = (0.0,) * N_AXES
    E_out: Vec[N_AXES] = (0.0,) * N_AXES
    credit: Vec[N_AXES] = (0.0,) * N_AXES
    margin: Vec[N_AXES] = (0.0,) * N_AXES
    unpaid: Vec[N_AXES] = (0.0,) * N_AXES
    received: Vec[N_AXES] = (0.0,) * N_AXES
    delta: Vec[N_AXES] = (0.0,) * N_AXES  # m, per axis
    lack: Vec[N_AXES] = (0.0,) * N_AXES
    refused: Vec[N_AXES] = (0.0,) * N_AXES
    F_before: Vec[N_AXES] = (0.0,) * N_AXES  # N, per axis
    tank: Vec[N_AXES] = (0.0,) * N_AXES
    sent: Vec[N_AXES] = (0.0,) * N_AXES
    got: Vec[N_AXES] = (0.0,) * N_AXES
    spilled: Vec[N_AXES] = (0.0,) * N_AXES
    drawn: Vec[N_AXES] = (0.0,) * N_AXES
    F_tlc: Vec[N_AXES] = (0.0,) * N_AXES  # N, per axis
    v_pred: Vec[N_AXES] = (0.0,) * N_AXES  # m/s, per axis
    sigma: Vec[N_AXES] = (0.0,) * N_AXES  # m/s, per channel (total: channel 0)
    v_mean: Vec[N_AXES] = (0.0,) * N_AXES  # m/s, per axis


_new_state = maker(SiteStateND)
_with_held = replacer(SiteStateND, ("F_held",))
_AXIS_FIELDS = tuple(n for n in SiteState._fields if n != "xc")  # the per-axis ones
assert set(_AXIS_FIELDS) == set(SiteStateND._fields)


def _generate(name: str, source: str):
    """A compiled, inlined function from generated straight-line source (as
    `telepass.sim.records` makes its readers): the per-axis views below, one line per field."""
    namespace = {"SiteState": SiteState, "SiteStateND": SiteStateND, "Packet": Packet,
                 "PacketND": PacketND}
    exec(compile(source, f"<telepass.sim.nd.sites: {name}>", "exec"), namespace)
    return njit(**{**JIT, "cache": False}, inline="always")(namespace[name])


def _axis_source(cls, nd, name: str) -> str:
    """`name(s, i)`: the `cls` record of axis i of the `nd` record s."""
    values = []
    for field in cls._fields:
        if field == "first":
            values.append("s.first")
        elif field in nd._fields:
            values.append(f"s.{field}[i]")
        else:
            values.append(repr(cls._field_defaults[field]))
    return f"def {name}(s, i):\n    return {cls.__name__}({', '.join(values)})\n"


def _join_source(cls, nd, name: str) -> str:
    """`name(a, b, c)`: the `nd` record of three per-axis `cls` records."""
    values = ["a.first" if f == "first" else f"(a.{f}, b.{f}, c.{f})" for f in nd._fields]
    return f"def {name}(a, b, c):\n    return {nd.__name__}({', '.join(values)})\n"


_axis_state = _generate("axis_state", _axis_source(SiteState, SiteStateND, "axis_state"))
_join_states = _generate("join_states", _join_source(SiteState, SiteStateND, "join_states"))
_axis_packet = _generate("axis_packet", _axis_source(Packet, PacketND, "axis_packet"))
_join_packets = _generate("join_packets", _join_source(Packet, PacketND, "join_packets"))


@njit(**JIT)
def initial_state_nd(q0_measured):
    """At rest before the run, reading `q0_measured` (a 3-tuple)."""
    return _new_state(q0_measured, True)


@njit(**JIT)
def at_rest_nd(q0_measured):
    """The packet a site holds of the other before the first arrives: at rest, no energy."""
    return PacketND(q0_measured, ZERO, ZERO, ZERO, ZERO, ZERO, ZERO, ZERO, ZERO)


@njit(**JIT, inline="always")
def _channel(x):
    """An energy of the total observer: channel 0, the others exactly 0."""
    return (x, 0.0, 0.0)


@njit(**JIT, inline="always")
def _axis_params(p, i):
    """Axis i of the site as a 1-DOF `SiteParams` (no state-space controller)."""
    g = p.axis_gains
    return SiteParams(p.is_master, p.sample_rate, p.mass[i], p.damping[i], p.resolution[i],
                      p.bias, p.noisy, p.max_force[i], p.velocity_measured,
                      (g[6 * i], g[6 * i + 1], g[6 * i + 2], g[6 * i + 3], g[6 * i + 4],
                       g[6 * i + 5]),
                      p.tdpc, p.dynamics, p.diss_m, p.diss_s, p.scale, p.alpha, p.max_damping,
                      p.damper, p.per_port, p.drift_gain, p.sensitivity[i], p.rx_scale,
                      p.ahead[i], False, (0.0,) * 16, (0.0,) * 24, (0.0,) * 4, p.two_layer,
                      p.tank_floor, p.tank_desired, p.tank_max, p.transfer_share,
                      p.tank_damping)


@njit(**JIT, inline="always")
def _sense_axis(p, s, q, v, F, noise, i):
    if i >= p.dof:  # an axis that does not move: no packet of its own
        return Packet(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return sense(_axis_params(p, i), _axis_state(s, i), q[i], v[i], F[i], noise[i])


@njit(**JIT, inline="always")
def _sense_total(p, s, q, v, F, noise):
    """`sites.sense` on vectors, the energies in channel 0 (nd-spec.md "Sites")."""
    T = 1.0 / p.sample_rate
    r, b = p.resolution, p.bias
    q_meas = (quantise(q[0], r[0]), quantise(q[1], r[1]), quantise(q[2], r[2]))
    F_meas = (F[0] + b, F[1] + b, F[2] + b)
    if p.noisy:
        F_meas = add(F_meas, noise)
    dq = sub(q_meas, s.q_prev)
    if p.velocity_measured:
        v_est = v
    elif s.first:
        v_est = ZERO
    else:
        v_est = scale(dq, p.sample_rate)
    Fh = s.F_held
    dH = (actuator_energy(Fh[0], dq[0]) + actuator_energy(Fh[1], dq[1])
          + actuator_energy(Fh[2], dq[2]))
    M, B, vp = p.mass, p.damping, s.v_prev
    if p.full:  # eq. (11) on vectors: v^T M v / 2
        dK = 0.5 * dot(v_est, matvec(p.inertia, v_est)) - 0.5 * dot(vp, matvec(p.inertia, vp))
    else:
        dK = ((kinetic_coenergy(M[0], v_est[0]) - kinetic_coenergy(M[0], vp[0]))
              + (kinetic_coenergy(M[1], v_est[1]) - kinetic_coenergy(M[1], vp[1]))
              + (kinetic_coenergy(M[2], v_est[2]) - kinetic_coenergy(M[2], vp[2])))
    dR = (viscous_dissipation(B[0], dq[0], T) + viscous_dissipation(B[1], dq[1], T)
          + viscous_dissipation(B[2], dq[2], T))
    E_in, E_out = split(s.E_in[0], s.E_out[0], dH)
    if p.two_layer:
        E_need = need(s.got[0], p.tank_desired if s.first else s.tank[0], p.tank_desired)
    else:
        E_need = E_out - s.credit[0] + s.lack[0]
    return PacketND(q_meas, v_est, F_meas, _channel(dH), _channel(dK), _channel(dR),
                    _channel(E_in), _channel(E_need), _channel(s.sent[0]))


@njit(**JIT, inline="always")
def sense_nd(p, s, q, v, F, noise):
    """Phase 1: this site's `PacketND` from its true position, velocity and port force
    (3-tuples) and this sample's force-sensor noise per axis (used when `p.noisy`)."""
    if p.per_axis:
        return _join_packets(_sense_axis(p, s, q, v, F, noise, 0),
                             _sense_axis(p, s, q, v, F, noise, 1),
                             _sense_axis(p, s, q, v, F, noise, 2))
    return _sense_total(p, s, q, v, F, noise)


@njit(**JIT, inline="always")
def _command_axis(p, s, own, other, i):
    """(state, F, F_pas) of axis i: the 1-DOF `command` (an axis beyond dof stays as it is)."""
    a = _axis_state(s, i)
    if i >= p.dof:
        return a, 0.0, 0.0
    return command(_axis_params(p, i), a, _axis_packet(own, i), _axis_packet(other, i))


@njit(**JIT, inline="always")
def _block(g, row, block, u):
    """Row `row` of the site's gain rows, block `block` (q_m, q_s, v_m, v_s, F_h, F_e),
    times the 3-vector u, summed x, y, z."""
    j = row * 6 * N_AXES + block * N_AXES
    return g[j] * u[0] + g[j + 1] * u[1] + g[j + 2] * u[2]


@njit(**JIT, inline="always")
def _row(g, r, q_m, q_s, v_m, v_s, F_h, F_e):
    """The command on axis r, summed as the 1-DOF `command` sums its row."""
    F = (((_block(g, r, 0, q_m) + _block(g, r, 1, q_s)) + _block(g, r, 2, v_m))
         + _block(g, r, 3, v_s))
    F += _block(g, r, 4, F_h) + _block(g, r, 5, F_e)
    return F


@njit(**JIT, inline="always")
def controller_nd(g, q_m, q_s, v_m, v_s, F_h, F_e):
    """The site's command, a 3-vector: its 3 rows of the gain matrix times its view."""
    return (_row(g, 0, q_m, q_s, v_m, v_s, F_h, F_e), _row(g, 1, q_m, q_s, v_m, v_s, F_h, F_e),
            _row(g, 2, q_m, q_s, v_m, v_s, F_h, F_e))


@njit(**JIT, inline="always")
def _diag_gain(p, i, j):
    """Axis i's own gain on signal j (the diagonal of block j)."""
    return p.axis_gains[6 * i + j]


@njit(**JIT, inline="always")
def _command_total(p, s, own, other):
    """`sites.command` on vectors with one observer per port (nd-spec.md "Command")."""
    m, sl = (own, other) if p.is_master else (other, own)
    T = 1.0 / p.sample_rate
    H = s.H[0]
    if p.tdpc and not p.per_port and not s.first:
        H = balance_update(H, m.dH[0], sl.dH[0], m.dK[0], sl.dK[0], m.dR[0], sl.dR[0],
                           p.dynamics, p.diss_m, p.diss_s, p.scale)
    out = max(-own.dH[0], 0.0)
    received = max(s.received[0], other.E_in[0])
    credit, margin, unpaid = observe(p.rx_scale * received, s.credit[0], s.E_out[0], out,
                                     own.dR[0], p.diss_m if p.is_master else p.diss_s,
                                     s.unpaid[0])
    delta = s.delta
    correction = ZERO
    q_other, v_other = other.q, other.v
    if p.per_port and not p.is_master:  # the slave's reference of the master
        correction = scale(delta, -p.drift_gain)
        q_other = sub(other.q, add(delta, scale(correction, T)))
        v_other = sub(other.v, correction)
    q_m, v_m = (m.q, m.v) if p.is_master else (q_other, v_other)
    q_s, v_s = (q_other, v_other) if p.is_master else (sl.q, sl.v)
    F = controller_nd(p.gains, q_m, q_s, v_m, v_s, m.F, sl.F)
    F_pas = ZERO
    lack = 0.0
    refused = s.refused[0]
    v_mean = ZERO if s.first else scale(sub(own.q, s.q_prev), p.sample_rate)
    v_next = (predicted_velocity(v_mean[0], s.v_mean[0]),
              predicted_velocity(v_mean[1], s.v_mean[1]),
              predicted_velocity(v_mean[2], s.v_mean[2]))
    R = p.reach
    sigma = prediction_error_nd(v_mean, s.v_pred, s.sigma[0], T) if p.per_port else 0.0
    if p.per_port and p.is_master:
        harvest = harvest_balance(own.E_in[0], p.rx_scale * other.E_need[0], p.harvest_mass,
                                  p.alpha)
        H = harvest
        F_pas = sub(master_force_nd(F, own.v, v_next, T, spendable(margin, T), harvest,
                                    p.alpha, p.max_damping, s.F_before, R, sigma, p.ahead), F)
    elif p.per_port:
        F_pc, extra, not_allowed = slave_correction_nd(F, v_next, T, margin, p.S, p.S_inv,
                                                       s.F_before, R, sigma)
        F_pas = sub(F_pc, F)
        refused = refused_outstanding(s.refused[0], not_allowed, margin)
        g_qm = (_diag_gain(p, 0, 0), _diag_gain(p, 1, 0), _diag_gain(p, 2, 0))
        g_qs = (_diag_gain(p, 0, 1), _diag_gain(p, 1, 1), _diag_gain(p, 2, 1))
        k = scale(g_qs, -1.0)
        if p.drift_gain > 0.0 and p.diss_s != NEVER:  # what closing the drift costs
            dF = (g_qm[0] * (other.q[0] - q_other[0]), g_qm[1] * (other.q[1] - q_other[1]),
                  g_qm[2] * (other.q[2] - q_other[2]))
            lack = max(closing_energy_nd(dF, k, p.damping, p.mass, p.drift_gain)
                       - max(margin, 0.0), 0.0)
        elif p.drift_gain > 0.0:  # the drift correction asks for its spring's energy
            nominal = add(mul(g_qm, other.q), mul(g_qs, sl.q))
            reference = add(mul(g_qm, q_other), mul(g_qs, sl.q))
            lack = max(drift_energy_nd(nominal, reference, k) - max(margin, 0.0), 0.0)
        lack += refused
        correction = add(correction, extra)
        delta = add(delta, scale(correction, T))
    elif p.damper:
        F_pas = scale(own.v, -modulated_damping(H, p.alpha, p.max_damping))
    tank, sent, got = s.tank[0], s.sent[0], s.got[0]
    spilled, drawn, F_tlc = s.spilled[0], s.drawn[0], s.F_tlc
    if p.two_layer:  # the passivity layer (`telepass.sim.tanks`), one tank per site
        drawn -= dot(s.F_tlc, sub(own.q, s.q_prev))
        got = max(s.got[0], other.E_sent[0])
        tank, spill = fill(p.tank_desired if s.first else s.tank[0], own.dH[0], got, s.got[0],
                           p.tank_max)
        spilled += spill
        e = (transfer(tank, p.tank_floor, p.transfer_share, lacking(other.E_need[0], s.sent[0]))
             if p.is_master else transfer(tank, p.tank_desired, p.transfer_share, math.inf))
        tank -= e
        sent += e
        d = tank_level_damping(tank, p.tank_desired, p.tank_damping) if p.is_master else 0.0
        v_ahead = (predicted_velocity(own.v[0], s.v_prev[0]),
                   predicted_velocity(own.v[1], s.v_prev[1]),
                   predicted_velocity(own.v[2], s.v_prev[2]))
        F_tank, F_tlc = tank_force_nd(F, d, own.v, v_ahead, T, tank, p.tank_floor, s.F_before,
                                      R)
        F_pas = sub(F_tank, F)
    held = saturate_nd(add(F, F_pas), p.max_force, p.max_force_norm)
    state = SiteStateND(own.q, False, own.v, held, _channel(H), _channel(own.E_in[0]),
                        _channel(s.E_out[0] + out), _channel(credit), _channel(margin),
                        _channel(unpaid), _channel(received), delta, _channel(lack),
                        _channel(refused), s.F_held, _channel(tank), _channel(sent),
                        _channel(got), _channel(spilled), _channel(drawn), F_tlc,
                        add(v_next, matvec(R, sub(held, s.F_before))), _channel(sigma), v_mean)
    return state, F, F_pas


@njit(**JIT, inline="always")
def command_nd(p, s, own, other):
    """Phase 2: (new state, command before its passivity controller, that controller's
    part), the forces 3-tuples; `own` this site's packet of this sample, `other` the newest
    received from the other site. The actuator holds the limited sum of the two."""
    if not p.per_axis:
        return _command_total(p, s, own, other)
    a, Fa, Pa = _command_axis(p, s, own, other, 0)
    b, Fb, Pb = _command_axis(p, s, own, other, 1)
    c, Fc, Pc = _command_axis(p, s, own, other, 2)
    state = _join_states(a, b, c)
    if p.max_force_norm < math.inf:  # the norm limit couples the axes' held forces
        state = _with_held(state, saturate_nd(state.F_held, p.max_force, p.max_force_norm))
    return state, (Fa, Fb, Fc), (Pa, Pb, Pc)


# A site's record as one row of floats (`telepass.sim.records`), for a flat real-time state.
site_row_nd = to_row
site_from_row_nd = reader(SiteParamsND)

"""Contact stability, defined physically: presses, rebounds and one verdict for each.

One definition serves `run`, `reproduce`, `sweep` and `complementarity` (through
`telepass.metrics.summary.summarise`). The slave is in contact while q_s < q_w.

- A **flight** is a run of samples out of contact; its height is its largest q_s - q_w.
- A **press** is the operator's push: it starts at the first contact and ends with a
  withdrawal, a flight of at least `press_gap` during which the operator has let go of the
  wall (the set-point, scaled to the slave, mu x_d, out of it; where the set-point is not
  known, any flight of the gap), or when the wall changes (a segment boundary), or at the end
  of the run (the press is then `complete = false`). Every other flight inside a press is a
  candidate rebound, however long: a slave thrown back while the operator keeps pushing has
  rebounded. The default gap is four periods of the slave's position loop, 2 pi sqrt(M_s / K)
  with K = -dF_s/dq_s of the controller (4 x 78 ms for the paper; its Fig. 4 rebound flights
  last 87-125 ms, its withdrawals 3.4 s).
- A **rebound** is such a flight higher than max(rebound_fraction x the press's peak
  penetration, rebound_floor): a separation of the order of the contact itself, not chatter
  (5 % of the paper's first press is 0.85 mm, below its 1.6 mm RMS tracking error in
  contact); the 1 um floor is the integrator's accuracy (halving the RK4 step moves q_s by
  less than that).
- The **verdict** of a press, from its rebounds: `stable` without one; `bouncing` when the
  chain is seen to give energy or not to lose it: a rebound at least `decay_ratio` (0.9) times
  as high as the one before, or a re-impact at least 0.9 times as fast as the impact before it
  (`impact_ratio`), or a contact phase that lets the slave go faster than it came in
  (`restitution` > 1), or three or more rebounds that keep coming into the last quarter of the
  press (it never settles); `decaying` otherwise (each rebound lower and slower, as a passive
  impact rebounds, once or a few times); `diverged` when the run diverged in the press or less
  than one gap after it.
- A segment's verdict is the worst of its presses (stable < decaying < bouncing),
  `no-contact` without a press, `diverged` when the run diverged in it or before it. Only
  `bouncing` and `diverged` count as unstable.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from telepass.config.schema import Scenario
from telepass.sim.jit import JIT
from telepass.sim.records import reader, to_row

# In the order "the worst of" takes them: an unreached segment (no sample of the run in it) is
# worse than none only where it is the only one; `runaway` is below `bouncing` so that a
# rebounding press keeps its verdict.
VERDICTS = ("no-contact", "unreached", "stable", "decaying", "runaway", "bouncing", "diverged")
NO_CONTACT, UNREACHED, STABLE, DECAYING, RUNAWAY, BOUNCING, DIVERGED = range(len(VERDICTS))
UNSTABLE = ("runaway", "bouncing", "diverged")
MIN_PERSISTENT = 3  # rebounds that keep coming to the press's end: bouncing, however they shrink
GAP_PERIODS = 4.0  # press_gap: this many periods of the slave's position loop
FALLBACK_GAP = 0.5  # s, when the slave has no position loop to take the period from
SETTLED_FRACTION = 0.25  # rebounds into the last quarter of a press: it never settled

# Columns of a press table row (times as sample indices; NaN where undefined).
PRESS_FIELDS = ("segment", "start", "end", "peak_penetration", "rebounds", "max_rebound",
                "rebound_ratio", "restitution", "impact_ratio", "verdict", "contact_episodes",
                "felt_stiffness", "complete")
(P_SEG, P_START, P_END, P_PEAK, P_REBOUNDS, P_MAX_REBOUND, P_RATIO, P_RESTITUTION, P_IMPACT,
 P_VERDICT, P_EPISODES, P_STIFFNESS, P_COMPLETE) = range(len(PRESS_FIELDS))
F_HEIGHT, F_END, F_RESTITUTION, F_IMPACT = range(4)  # columns of the flights of a press


def is_unstable(verdict: str) -> bool:
    return verdict in UNSTABLE


def segment_verdicts(metrics: dict) -> str:
    """`stable / bouncing (4 rebounds)`: each segment's verdict in a RUN dict, for tables."""
    return " / ".join(s["verdict"] + (f" ({s['rebounds']} rebounds)" if s["rebounds"] else "")
                      for s in metrics["segments"])


def default_press_gap(scenario: Scenario) -> float:
    """GAP_PERIODS periods of the slave's position loop, 2 pi sqrt(M_s / K), in seconds
    (FALLBACK_GAP when the controller gives the slave no position stiffness)."""
    from telepass.controllers.gains import static_gain

    if scenario.dof > 1:  # per-axis or matrix gains and masses: the slowest axis's loop
        stiffness, mass = _slowest_slave_loop(scenario)
    else:
        stiffness, mass = -static_gain(scenario.controller)[1, 1], scenario.slave.mass
    if stiffness <= 0.0:
        return FALLBACK_GAP
    return GAP_PERIODS * 2.0 * math.pi * math.sqrt(mass / stiffness)


def _slowest_slave_loop(scenario: Scenario) -> tuple[float, float]:
    """(K, M) of a dof > 1 slave's slowest position loop: the least eigenvalue of the
    symmetric part of -dF_s/dq_s and the largest of the slave's inertia."""
    from telepass.config.devices import device_axes
    from telepass.controllers.gains_nd import block, gain_matrix_nd

    n = scenario.dof
    K = -block(gain_matrix_nd(scenario), 1, "q_s")[:n, :n]
    inertia = device_axes(scenario, "slave").inertia
    return (float(np.linalg.eigvalsh((K + K.T) / 2.0).min()),
            float(np.linalg.eigvalsh(inertia).max()))


class ContactParams(NamedTuple):
    """How presses and rebounds are told apart (`[contact]`, defined above); compiled code
    takes its row (`telepass.sim.records`)."""

    press_gap: float  # s
    rebound_fraction: float
    rebound_floor: float  # m
    decay_ratio: float


_contact = reader(ContactParams, inline=True)


def contact_parameters(scenario: Scenario) -> np.ndarray:
    """The `ContactParams` row of a scenario."""
    c = scenario.contact
    gap = default_press_gap(scenario) if c.press_gap is None else c.press_gap
    return to_row(ContactParams(gap, c.rebound_fraction, c.rebound_floor, c.decay_ratio))


@njit(**JIT, nogil=True)
def classify(flights, n_flights, peak, start, end, params):
    """Verdict of one press from its internal flights: (verdict, rebounds, max, ratio, e, i).

    `flights[:n_flights]` rows: height, the sample that ended the flight, the restitution of
    the contact phase it left (exit over entry speed) and the re-entry speed over that phase's
    entry speed; the press covers samples start .. end - 1. Of its rebounds: `ratio`, the
    largest ratio of successive heights (NaN with fewer than two), `e` the largest
    restitution and `i` the largest impact-speed ratio (NaN without a rebound).
    """
    c = _contact(params)
    threshold = max(c.rebound_fraction * peak, c.rebound_floor)
    n, highest, ratio, e, impact = 0, 0.0, math.nan, math.nan, math.nan
    previous, last = 0.0, -1
    for j in range(n_flights):
        h = flights[j, F_HEIGHT]
        if h <= threshold:
            continue
        if n > 0:
            ratio = _larger(ratio, h / previous)
        e = _larger(e, flights[j, F_RESTITUTION])
        impact = _larger(impact, flights[j, F_IMPACT])
        n += 1
        highest = max(highest, h)
        previous, last = h, flights[j, F_END]
    if n == 0:
        return STABLE, 0, 0.0, ratio, e, impact
    grows = (n >= 2 and ratio >= c.decay_ratio) or impact >= c.decay_ratio
    persists = n >= MIN_PERSISTENT and end - last < SETTLED_FRACTION * (end - start)
    active = e > 1.0  # the contact gave the slave more speed than it brought in
    verdict = BOUNCING if grows or persists or active else DECAYING
    return verdict, n, highest, ratio, e, impact


@njit(**JIT, nogil=True, inline="always")
def _larger(current, value):
    return value if math.isnan(current) else max(current, value)


FIT_MIN_SAMPLES = 8  # fewer contact samples: no felt stiffness


@njit(**JIT, nogil=True, inline="always")
def fit_add(A, b, dq, v, a, y):
    """Add one sample to the normal equations of y = c0 dq + c1 v + c2 a + c3."""
    x0, x1, x2 = dq, v, a
    A[0, 0] += x0 * x0
    A[0, 1] += x0 * x1
    A[0, 2] += x0 * x2
    A[0, 3] += x0
    A[1, 1] += x1 * x1
    A[1, 2] += x1 * x2
    A[1, 3] += x1
    A[2, 2] += x2 * x2
    A[2, 3] += x2
    A[3, 3] += 1.0
    b[0] += x0 * y
    b[1] += x1 * y
    b[2] += x2 * y
    b[3] += y


@njit(**JIT, nogil=True)
def felt_stiffness(A, b):
    """The stiffness felt: -c0 of the least-squares fit of the felt force -F_h on the master's
    displacement, velocity and acceleration and a constant (so the master's own inertia and
    friction, which the operator feels too, are not taken for the wall). NaN when the contact
    samples are too few or do not excite the terms apart."""
    if A[3, 3] < FIT_MIN_SAMPLES:
        return math.nan
    # Element by element rather than np.diag, np.outer and array division (the same
    # operations in the same order, so the same bits): those took 4 of the 10 s this function
    # took to compile.
    scale = np.empty(4)  # equilibrate: displacements are mm, accelerations m/s^2
    for i in range(4):
        scale[i] = math.sqrt(A[i, i])
        if scale[i] == 0.0:
            return math.nan
    N, rhs = np.empty((4, 4)), np.empty(4)
    for i in range(4):
        rhs[i] = b[i] / scale[i]
        for j in range(4):
            N[i, j] = A[min(i, j), max(i, j)] / (scale[i] * scale[j])
    if np.linalg.cond(N) > 1e10:
        return math.nan
    return -(np.linalg.solve(N, rhs)[0] / scale[0])


def described_stiffness(value: float, samples: int | None) -> tuple[float | None, str | None]:
    """(felt stiffness, None) when the fit describes the contact, else (None, the reason):
    a negative fit (the force felt does not grow with the penetration: the contact bounces
    or the force lags it), or no fit (`samples`, the contact samples, when known)."""
    if math.isfinite(value) and value >= 0.0:
        return value, None
    if math.isfinite(value):
        return None, (f"the fit is negative ({value:.3g} N/m): the force felt does not grow "
                      "with the penetration")
    if samples is not None and samples < FIT_MIN_SAMPLES:
        return None, f"{samples} contact samples, fewer than {FIT_MIN_SAMPLES}"
    return None, ("too few contact samples, or a motion that does not tell displacement, "
                  "velocity and acceleration apart")


@njit(**JIT, nogil=True)
def press_table(q_s, v_s, q_m, v_m, F_h, pushing, n_valid, diverged, sample_rate, q_w,
                starts, params, presses):
    """Find the presses of a run and classify them into `presses` (rows: PRESS_FIELDS).

    `pushing[k]` says whether the operator pushes into the wall at sample k (the set-point,
    scaled to the slave, behind the wall), or is empty when that is not known: a flight of at
    least the gap ends a press only if the operator withdrew during it. A segment boundary
    (the wall changes) and the end of the run end a press too. `presses` needs
    n_valid // 2 + 1 rows at most. Returns the number of presses.
    """
    gap_samples = _contact(params).press_gap * sample_rate
    intent = pushing.shape[0] > 0
    flights = np.empty((n_valid // 2 + 1, 4))  # F_HEIGHT, F_END, F_RESTITUTION, F_IMPACT
    A, b = np.zeros((4, 4)), np.zeros(4)
    v_in, e_flight = 0.0, 0.0  # entry speed of the contact phase, restitution of the flight
    n_press = 0
    open_ = False
    # np.int64(0), not 0: classify would be compiled once more for a literal 0 argument
    n_flights = np.int64(0)
    peak = 0.0
    episodes = 0
    flight_start, flight_h, withdrew = -1, 0.0, False
    last_contact_end = 0
    seg, press_seg, press_start = 0, 0, np.int64(0)
    was_in = False
    for k in range(n_valid + 1):
        in_contact = k < n_valid and q_s[k] < q_w
        if k < n_valid:
            t = k / sample_rate
            while seg + 1 < starts.shape[0] and starts[seg + 1] <= t:
                seg += 1
        if not in_contact and k < n_valid and intent and not pushing[k]:
            withdrew = True
        # A press ends at a withdrawal, at a segment boundary, or at the end of the run.
        withdrawal = (not in_contact and not was_in and k - flight_start >= gap_samples
                      and (withdrew or not intent))
        ends = open_ and (withdrawal or seg != press_seg or k == n_valid)
        if ends:
            end = last_contact_end if not was_in else k
            verdict, nr, hmax, ratio, e, impact = classify(flights, n_flights, peak,
                                                           press_start, end, params)
            if diverged and k == n_valid and k - end < gap_samples:
                verdict = DIVERGED
            row = presses[n_press]
            row[P_SEG], row[P_START], row[P_END] = press_seg, press_start, end
            row[P_PEAK], row[P_REBOUNDS], row[P_MAX_REBOUND] = peak, nr, hmax
            row[P_RATIO], row[P_VERDICT], row[P_EPISODES] = ratio, verdict, episodes
            row[P_RESTITUTION], row[P_IMPACT] = e, impact
            row[P_STIFFNESS] = felt_stiffness(A, b)
            row[P_COMPLETE] = 0.0 if k == n_valid and not withdrawal else 1.0
            n_press += 1
            open_ = False
        if k == n_valid:
            break
        if in_contact:
            if not was_in or not open_:
                if open_:  # a rebound: the operator kept pushing, or the flight was short
                    f = flights[n_flights]
                    f[F_HEIGHT], f[F_END], f[F_RESTITUTION] = flight_h, k, e_flight
                    f[F_IMPACT] = abs(v_s[k]) / v_in if v_in > 0.0 else math.inf
                    n_flights += 1
                else:
                    open_, press_seg, press_start = True, seg, k
                    n_flights, peak, episodes = 0, 0.0, 0
                    A[:, :], b[:] = 0.0, 0.0
                episodes += 1
                v_in = abs(v_s[k])
            peak = max(peak, q_w - q_s[k])
            a_m = (v_m[k] - v_m[k - 1]) * sample_rate if k > 0 else 0.0
            fit_add(A, b, q_m[k] - q_m[press_start], v_m[k], a_m, -F_h[k])
        else:
            if was_in or k == 0:
                flight_start, flight_h, withdrew = k, 0.0, False
                last_contact_end = k
                e_flight = abs(v_s[k]) / v_in if v_in > 0.0 else math.inf
                if intent and not pushing[k]:
                    withdrew = True
            flight_h = max(flight_h, q_s[k] - q_w)
        was_in = in_contact
    return n_press


def further_wall_presses(scenario: Scenario, out: np.ndarray, n_valid: int,
                         x_d: np.ndarray) -> list[np.ndarray]:
    """The press table of each further wall (`environment.walls.i`, 1-DOF planes), found as
    the paper wall's are: along its own normal n (the slave at n q_s, in contact below the
    wall's offset, the operator pushing while n mu x_d is), split at its own segments'
    starts. A wall of 0 N/m and no damping has no press. `x_d`: as `press_table` takes it."""
    from telepass.sim.signals import F_H, Q_M, Q_S, V_M, V_S

    mu, rate = scenario.controller.position_scale, float(scenario.sample_rate)
    params = contact_parameters(scenario)
    tables = []
    for wall in scenario.environment.walls:
        segments = wall.schedule()
        presses = np.empty((n_valid // 2 + 1, len(PRESS_FIELDS)))
        count = 0
        if wall.damping > 0.0 or any(seg.stiffness > 0.0 for seg in segments):
            n = wall.normal[0]
            pushing = (n * (mu * x_d[:n_valid]) < wall.offset if x_d.shape[0]
                       else np.zeros(0, dtype=bool))
            count = press_table(n * out[Q_S], out[V_S], out[Q_M], out[V_M], out[F_H], pushing,
                                n_valid, n_valid < out.shape[1], rate, wall.offset,
                                np.array([seg.start for seg in segments]), params, presses)
        tables.append(presses[:count])
    return tables


"""Contact stability, defined physically: presses, rebounds and one verdict for each.

One definition serves `run`, `reproduce`, `sweep` and `complementarity` (through
`telepass.metrics.summarise`). The slave is in contact while q_s < q_w.

- A **flight** is a run of samples out of contact; its height is its largest q_s - q_w.
- A **press** is a run of contact phases separated by flights shorter than `press_gap`: the
  operator's approach starts it, the withdrawal (a flight of `press_gap` or longer) ends it.
  The default gap comes from the contact dynamics that bring a rebounding slave back while the
  operator keeps pushing: the slave's own position loop (stiffness K = -dF_s/dq_s of the
  controller) within about one period 2 pi sqrt(M_s / K) (78 ms for the paper; its Fig. 4
  rebound flights last 87-125 ms), and, when the rebound throws the master back, the
  operator's grip on it, the human spring K_h on the master mass, within one period
  2 pi sqrt(M_m / K_h) (1.12 s for the paper). The gap is the longer of four slave-loop periods
  and one grip period; the paper's withdrawals last 3.4 s or more.
- A **rebound** is a flight inside a press higher than max(rebound_fraction x the press's peak
  penetration, rebound_floor). In a force-reflecting chain the force felt follows the
  penetration, so a rebound below 5 % of it is a ripple under the human force-discrimination
  threshold (about 7-10 %); the 1 um floor is the integrator's accuracy (halving the RK4 step
  moves q_s by less than that).
- The **verdict** of a press, from its rebound heights h_1, h_2, ...: `stable` without a
  rebound; `bouncing` when a rebound is at least `decay_ratio` (0.9) times as high as the one
  before (the heights do not shrink), or when at least three rebounds keep coming into the
  last quarter of the press (the contact never settles); `decaying` otherwise (a
  passive impact rebounds like this, once or a few times, each lower); `diverged` when the run
  diverged in the press or less than one gap after it.
- A segment's verdict is the worst of its presses (stable < decaying < bouncing; a press that
  spans a segment boundary belongs to both), `no-contact` without a press, `diverged` when the
  run diverged in it or before it.
  Only `bouncing` and `diverged` count as unstable.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from telepass.scenario import Scenario

VERDICTS = ("no-contact", "stable", "decaying", "bouncing", "diverged")
NO_CONTACT, STABLE, DECAYING, BOUNCING, DIVERGED = range(len(VERDICTS))
UNSTABLE = ("bouncing", "diverged")
MIN_PERSISTENT = 3  # rebounds that keep coming to the press's end: bouncing, however they shrink
GAP_PERIODS = 4.0  # press_gap: at least this many periods of the slave's position loop
SETTLED_FRACTION = 0.25  # rebounds into the last quarter of a press: it never settled

# Columns of a press table row (times as sample indices; NaN where undefined).
PRESS_FIELDS = ("segment", "last_segment", "start", "end", "peak_penetration", "rebounds",
                "max_rebound", "rebound_ratio", "verdict", "contact_episodes", "felt_stiffness")
(P_SEG, P_LAST_SEG, P_START, P_END, P_PEAK, P_REBOUNDS, P_MAX_REBOUND, P_RATIO, P_VERDICT,
 P_EPISODES, P_STIFFNESS) = range(len(PRESS_FIELDS))


def is_unstable(verdict: str) -> bool:
    return verdict in UNSTABLE


def segment_verdicts(metrics: dict) -> str:
    """`stable / bouncing (4 rebounds)`: each segment's verdict in a RUN dict, for tables."""
    return " / ".join(s["verdict"] + (f" ({s['rebounds']} rebounds)" if s["rebounds"] else "")
                      for s in metrics["segments"])


def default_press_gap(scenario: Scenario) -> float:
    """The longer of GAP_PERIODS periods of the slave's position loop, 2 pi sqrt(M_s / K),
    and one period of the operator's grip, 2 pi sqrt(M_m / K_h), in seconds."""
    from telepass.controllers import gain_matrix

    periods = []
    for mass, stiffness, count in (
            (scenario.slave.mass, -gain_matrix(scenario.controller)[1, 1], GAP_PERIODS),
            (scenario.master.mass, scenario.human.stiffness, 1.0)):
        if stiffness > 0.0:
            periods.append(count * 2.0 * math.pi * math.sqrt(mass / stiffness))
    return max(periods, default=1.0)


def contact_parameters(scenario: Scenario) -> np.ndarray:
    """(press_gap [s], rebound_fraction, rebound_floor [m], decay_ratio) of a scenario."""
    c = scenario.contact
    gap = default_press_gap(scenario) if c.press_gap is None else c.press_gap
    return np.array([gap, c.rebound_fraction, c.rebound_floor, c.decay_ratio])


@njit(cache=True, nogil=True)
def classify(heights, recontacts, n_flights, peak, start, end, params):
    """Verdict of one press from its internal flights: (verdict, rebounds, max, ratio).

    `heights[:n_flights]` are the flights' heights, `recontacts` the samples at which each
    flight ended; the press covers samples start .. end - 1; `ratio` is the largest ratio of
    successive rebound heights (NaN with fewer than two rebounds).
    """
    threshold = max(params[1] * peak, params[2])
    n, highest, ratio = 0, 0.0, math.nan
    previous, last = 0.0, -1
    for i in range(n_flights):
        h = heights[i]
        if h <= threshold:
            continue
        if n > 0:
            r = h / previous
            ratio = r if math.isnan(ratio) else max(ratio, r)
        n += 1
        highest = max(highest, h)
        previous, last = h, recontacts[i]
    if n == 0:
        return STABLE, 0, 0.0, ratio
    grows = n >= 2 and ratio >= params[3]
    persists = n >= MIN_PERSISTENT and end - last < SETTLED_FRACTION * (end - start)
    return (BOUNCING if grows or persists else DECAYING), n, highest, ratio


@njit(cache=True, nogil=True)
def slope(n, sx, sy, sxx, sxy):
    """Least-squares slope of y on x from sums (NaN when x does not vary)."""
    if n < 3:
        return math.nan
    var = sxx - sx * sx / n
    if not var > 1e-18 * max(sxx, 1e-300):
        return math.nan
    return (sxy - sx * sy / n) / var


@njit(cache=True, nogil=True)
def press_table(q_s, q_m, F_h, n_valid, diverged, sample_rate, q_w, starts, params, presses):
    """Find the presses of a run and classify them into `presses` (rows: PRESS_FIELDS).

    `presses` needs n_valid // 2 + 1 rows at most. Felt stiffness: -(slope of the felt force
    -F_h against q_m) over the press's contact samples, q_m taken from its first one.
    Returns the number of presses.
    """
    gap_samples = params[0] * sample_rate
    heights = np.empty(n_valid // 2 + 1)
    recontacts = np.empty(n_valid // 2 + 1, dtype=np.int64)
    n_press = 0
    open_ = False
    n_flights = 0
    peak = 0.0
    episodes = 0
    flight_start, flight_h = -1, 0.0
    last_contact_end = 0
    seg, press_seg, last_seg, press_start = 0, 0, 0, 0
    x0, n, sx, sy, sxx, sxy = 0.0, 0, 0.0, 0.0, 0.0, 0.0
    was_in = False
    for k in range(n_valid + 1):
        in_contact = k < n_valid and q_s[k] < q_w
        # A press ends at a flight of gap_samples, or at the end of the run.
        ends = open_ and ((not in_contact and not was_in and k - flight_start >= gap_samples)
                          or k == n_valid)
        if ends:
            end = last_contact_end if not was_in else k
            verdict, nr, hmax, ratio = classify(heights, recontacts, n_flights, peak,
                                                press_start, end, params)
            if diverged and k == n_valid and k - end < gap_samples:
                verdict = DIVERGED
            row = presses[n_press]
            row[P_SEG], row[P_LAST_SEG] = press_seg, last_seg
            row[P_START], row[P_END] = press_start, end
            row[P_PEAK], row[P_REBOUNDS], row[P_MAX_REBOUND] = peak, nr, hmax
            row[P_RATIO], row[P_VERDICT], row[P_EPISODES] = ratio, verdict, episodes
            row[P_STIFFNESS] = -slope(n, sx, sy, sxx, sxy)
            n_press += 1
            open_ = False
        if k == n_valid:
            break
        t = k / sample_rate
        while seg + 1 < starts.shape[0] and starts[seg + 1] <= t:
            seg += 1
        if in_contact:
            if not was_in:
                if open_:  # a flight shorter than the gap: inside the press
                    heights[n_flights] = flight_h
                    recontacts[n_flights] = k
                    n_flights += 1
                else:
                    open_, press_seg, press_start = True, seg, k
                    n_flights, peak, episodes = 0, 0.0, 0
                    x0, n, sx, sy, sxx, sxy = q_m[k], 0, 0.0, 0.0, 0.0, 0.0
                episodes += 1
            peak = max(peak, q_w - q_s[k])
            last_seg = seg
            x, y = q_m[k] - x0, -F_h[k]
            n += 1
            sx += x
            sy += y
            sxx += x * x
            sxy += x * y
        else:
            if was_in or k == 0:
                flight_start, flight_h = k, 0.0
                last_contact_end = k
            flight_h = max(flight_h, q_s[k] - q_w)
        was_in = in_contact
    return n_press

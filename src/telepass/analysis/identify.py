"""The hybrid matrix measured on the simulated chain, against the two models (`telepass identify`).

The master is driven through a stiff grip (the human is a termination: h does not depend on
it) with a small sinusoidal set-point, TDPC off unless asked. From the first harmonics of the
sampled port signals (least squares on cos, sin and a constant over whole periods after the
transient), two independent experiments give all four entries of h:

- slave free (the wall far away, F_e = 0): F_h = h11 v_m, v_s = h21 v_m;
- slave pressed into a stiff wall with a preload, so it stays in contact:
  h12 = (F_h - h11 v_m) / F_e, h22 = (v_s - h21 v_m) / F_e.

The sampled chain is periodically time-varying: images at k f_s +- f are left out of the
fundamental, which is what the frequency-domain models describe.
"""

from __future__ import annotations

import math

import numpy as np

from telepass.analysis.domain import check_registers
from telepass.analysis.frequency_response import TwoPort
from telepass.analysis.reports import IdentifyReport
from telepass.analysis.sampled_poles import closed_loop_poles
from telepass.analysis.twoport import MODELS, Chain, channel_report
from telepass.config.loading import load_scenario
from telepass.config.presets import PRESETS
from telepass.config.schema import Scenario
from telepass.errors import ScenarioError
from telepass.sim.simulate import simulate

GRIP_STIFFNESS, GRIP_DAMPING = 1000.0, 20.0  # N/m, Ns/m: the driving grip
AMPLITUDE = 1e-3  # m, set-point sinusoid
PRELOAD = -0.02  # m, set-point offset pressing the slave into the wall at 0
SETTLE = 1.5  # s before the analysis window, at least
SETTLE_DECAYS = 17.0  # and at least this many time constants of the slowest pole (e^-17)
MAX_SETTLE = 30.0  # s
MIN_WINDOW, MIN_PERIODS = 0.5, 5  # s and periods in the analysis window
COMPARE_HZ = 50.0  # max_relative_error is taken up to this frequency
DEFAULT_FREQUENCIES = tuple(float(f) for f in np.geomspace(1.0, 200.0, 12))


def check_experiment(tdpc: str, wall: float) -> None:
    """Refuse (ScenarioError) an unknown TDPC preset or a wall outside (0, 1e7) N/m."""
    if tdpc not in PRESETS:
        raise ScenarioError("--tdpc", None, f"unknown preset {tdpc!r}")
    if not (wall > 0 and wall < 1e7):
        raise ScenarioError("--wall", None, f"must be a stiffness in (0, 1e7) N/m (got {wall})")


def phasor(t: np.ndarray, x: np.ndarray, f: float) -> complex:
    """Complex amplitude X of x(t) ~ Re{X e^{j 2 pi f t}} + c (least squares)."""
    w = 2 * math.pi * f
    A = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(A, x, rcond=None)
    return complex(a, -b)


def settle_time(scenario: Scenario, wall: float) -> float:
    """Seconds before the analysis window: SETTLE, or SETTLE_DECAYS time constants of the
    slowest pole of the experiments' loops (sampled model, grip on the master, slave free or on
    the wall) when that is longer (at most MAX_SETTLE). The preload's transient must have died
    out: a 20 ms channel delay brings the paper's contact mode to 4.4 1/s (1.5 s would leave
    e^-6.6 of it, 10 % of h12 at 47 Hz); without delay the slowest is 11.4 1/s (1.5 s = 17).
    Delays beyond `design`'s register cap are refused (ScenarioError), as there."""
    check_registers(scenario)
    chain = Chain.from_scenario(scenario, "sampled")
    decay = min(float(np.min(-closed_loop_poles(chain, k, 0.0, (0.0, GRIP_DAMPING,
                                                                   GRIP_STIFFNESS)).real))
                for k in (0.0, wall))
    if decay <= 0.0:  # unstable: the run says so (the slave leaves the wall or diverges)
        return SETTLE
    return min(MAX_SETTLE, max(SETTLE, SETTLE_DECAYS / decay))


def _experiment(scenario: Scenario, f: float, wall: float | None, tdpc: str,
                settle: float = SETTLE):
    """Phasors (v_m, F_h, v_s, F_e) of one sinusoidal run; `wall`: stiffness at 0, or free."""
    periods = max(MIN_PERIODS, math.ceil(MIN_WINDOW * f))
    window = periods / f
    over = {"human.stiffness": GRIP_STIFFNESS, "human.damping": GRIP_DAMPING,
            "human.setpoint": {"type": "sine", "amplitude": AMPLITUDE, "frequency": f,
                               "offset": PRELOAD if wall is not None else 0.0},
            "duration": settle + window, "master.initial_position": 0.0,
            "environment.wall_position": 0.0 if wall is not None else -1e3,
            "environment.damping": 0.0,
            "environment.segments": [{"start": 0.0, "stiffness": wall or 0.0}]}
    result = simulate(load_scenario(scenario, over), tdpc=tdpc)
    t = np.arange(len(result.q_s)) / scenario.sample_rate
    keep = t >= t[-1] - window + 0.5 / scenario.sample_rate
    if wall is not None and not np.all(result.q_s[keep] < 0.0):  # NaN too: diverged
        raise ScenarioError(f"scenario '{scenario.name}'", None, f"identify: the slave left the "
                            f"wall of {wall:g} N/m at {f:g} Hz in the contact experiment, so h12 "
                            "and h22 cannot be measured (the chain is not stable pressed on it: "
                            "try a softer --wall, or TDPC)")
    return tuple(phasor(t[keep], getattr(result, name)[keep], f)
                 for name in ("v_m", "F_h", "v_s", "F_e"))


def measured_hybrid(scenario: Scenario, frequencies, wall: float = 2000.0,
                    tdpc: str = "none") -> np.ndarray:
    """h measured at each frequency (Hz), shape (n, 2, 2)."""
    h = np.empty((len(frequencies), 2, 2), dtype=complex)
    settle = settle_time(scenario, wall)
    for i, f in enumerate(frequencies):
        vm, fh, vs, _ = _experiment(scenario, f, None, tdpc, settle)
        h11, h21 = fh / vm, vs / vm
        vm, fh, vs, fe = _experiment(scenario, f, wall, tdpc, settle)
        h[i] = [[h11, (fh - h11 * vm) / fe], [h21, (vs - h21 * vm) / fe]]
    return h


def identify(scenario: Scenario, frequencies=DEFAULT_FREQUENCIES, wall: float = 2000.0,
             tdpc: str = "none") -> IdentifyReport:
    """The `telepass identify` answer: h measured at `frequencies` (Hz) and both models there."""
    f = np.asarray(frequencies, dtype=float)
    measured = TwoPort(f, measured_hybrid(scenario, f, wall, tdpc), "measured (kernel)")
    models = {m: TwoPort.of(Chain.from_scenario(scenario, m), f) for m in MODELS}
    return IdentifyReport(scenario, tdpc, wall,
                          channel_report(scenario, Chain.from_scenario(scenario, "sampled")),
                          COMPARE_HZ, measured, models)

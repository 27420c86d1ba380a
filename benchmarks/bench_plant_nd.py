"""Median wall time of the plant alone over a 15 s paper-length run (1 kHz): the 1-DOF
`_rk4_period` against the n-DOF `rk4_period_nd`, in one run, after a warm-up.

Run: .venv/bin/python benchmarks/bench_plant_nd.py [--repeat N]
Both are driven by the same held forces (a 1-DOF `paper` run's, along x) from a compiled
loop over the periods, so the times are the plant's own; the n-DOF plant also with a corner
of two further planes with friction and a sphere (the wall loop's cost). On a shared
machine a run is preempted in whole scheduler ticks (seen as times of 3, 7, 11 ms for one
3 ms loop): compare the fastest where the medians are far apart.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from numba import njit

import telepass
from telepass.sim.nd.plant import (
    initial_state_nd,
    plant_nd,
    rk4_period_nd,
    setpoint_table_nd,
    substeps_nd,
)
from telepass.sim.plant import N_STATE, _rk4_period
from telepass.sim.setpoints import setpoint_table
from telepass.sim.simulate import plant, plant_substeps

FRICTION = {"stiffness": 2000.0, "damping": 5.0, "friction_viscous": 2.0,
            "friction_coulomb": 0.3}
WALLS = [{"type": "plane", "normal": [0.0, 1.0, 0.0], "offset": -0.01, **FRICTION},
         {"type": "plane", "normal": [0.0, 0.0, 1.0], "offset": -0.01, **FRICTION},
         {"type": "sphere", "centre": [0.0, 0.05, 0.05], "radius": 0.02, **FRICTION}]


@njit
def _run_1d(T, n_sub, x, p, sp, rate, Fm, Fs):
    x_d, xdot_d = sp[0, 0], sp[1, 0]
    for k in range(len(Fm)):
        x_d, xdot_d = _rk4_period(k, T, n_sub, x, p, sp, rate, x_d, xdot_d, Fm[k], Fs[k])


@njit
def _run_nd(T, n_sub, x, p, sp, Fm, Fs):
    for k in range(len(Fm)):
        rk4_period_nd(k, T, n_sub, x, p, sp, (Fm[k], 0.0, 0.0), (Fs[k], 0.0, 0.0))


def medians(fns: dict, repeat: int) -> dict:
    """(median, fastest) seconds of each function, after a warm-up, the repeats interleaved
    (on a shared machine a slow spell then slows every one alike; the fastest is the least
    disturbed)."""
    for fn in fns.values():
        fn()  # warm-up: compiles
    times: dict = {name: [] for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return {name: (statistics.median(t), min(t)) for name, t in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=30)
    args = parser.parse_args()
    r = telepass.simulate("paper")
    sc1, s = r.scenario, r.series
    n = sc1.n_samples
    Fm = np.ascontiguousarray((np.asarray(s["F_m"]) + np.asarray(s["F_pas"]))[:n])
    Fs = np.ascontiguousarray((np.asarray(s["F_s"]) + np.asarray(s["F_pas_s"]))[:n])
    T, rate = 1.0 / sc1.sample_rate, float(sc1.sample_rate)
    n_sub = plant_substeps(sc1)
    p1, sp1 = plant(sc1), setpoint_table(sc1.human.setpoint, rate, n, n_sub)
    fns = {"1-DOF _rk4_period": lambda: _run_1d(T, n_sub, np.zeros(N_STATE), p1, sp1, rate,
                                                Fm, Fs)}
    steps = {}
    for label, overrides in (("dof = 3, paper wall", {"dof": 3}),
                             ("dof = 3, + 3 walls, friction", {"dof": 3,
                                                               "environment.walls": WALLS})):
        sc = telepass.load_scenario("paper", overrides)
        m = steps[label] = substeps_nd(sc)
        p, sp = plant_nd(sc), setpoint_table_nd(sc, m)
        fns[label] = lambda p=p, sp=sp, m=m: _run_nd(T, m, initial_state_nd(p), p, sp, Fm, Fs)
    times = medians(fns, args.repeat)
    print(f"paper plant: {sc1.duration:g} s at {rate:g} Hz, {n_sub} RK4 steps per period "
          f"(1-DOF), median (fastest) of {args.repeat} after a warm-up")
    one, one_min = times["1-DOF _rk4_period"]
    for label, (t, t_min) in times.items():
        extra = (f"  ({t / one:.2f}x; fastest {t_min / one_min:.2f}x, {steps[label]} RK4 steps)"
                 if label in steps else "")
        print(f"  {label:28s} {t * 1e3:7.2f} ms ({t_min * 1e3:6.2f}){extra}")

if __name__ == "__main__":
    main()

"""Which energy is more conservative (README, "Total or per-axis energy"): measured with the
kernel on `examples/tilted-wall.toml` under `extended`, and the same chain turned so that the
wall's normal is the x axis (the axis-aligned control)."""

from pathlib import Path

import numpy as np
import pytest

import telepass

EXAMPLE = Path(__file__).parents[2] / "examples" / "tilted-wall.toml"
# the same press and stroke with n = x and the stroke along y
ALIGNED = ["environment.wall_normal=[1.0, 0.0]", "human.setpoint.centre=[-0.1, 0.0]",
           "human.setpoint.amplitude=[0.0, 0.15]", "human.setpoint.phase=[0.0, 0.0]"]


def _run(energy: str, extra=()):
    return telepass.simulate(str(EXAMPLE), "extended", overrides=[f"tdpc.energy={energy}",
                                                                   *extra])


def _damper(run) -> tuple[float, int]:
    """(J the master and slave dampers took out, -sum F_pas(k) . (q(k+1) - q(k)) over both
    ports; samples where the master's damper acts)."""
    s = run.series
    total = 0.0
    for F, q in (("F_pas", "q_m"), ("F_pas_s", "q_s")):
        for axis in "xy":
            total -= float(np.sum(np.asarray(s[f"{F}_{axis}"])[:-1]
                                  * np.diff(np.asarray(s[f"{q}_{axis}"]))))
    active = np.hypot(s["F_pas_x"], s["F_pas_y"]) > 0
    return total, int(active.sum())


@pytest.fixture(scope="module")
def runs():
    return {(frame, energy): _run(energy, ALIGNED if frame == "aligned" else ())
            for frame in ("tilted", "aligned") for energy in ("total", "per-axis")}


def test_the_wall_moves_energy_between_the_axes(runs):
    """Sliding along the tilted wall, its force F_n n on the slave moving along t takes energy
    out of one axis and gives it to the other (measured: it gives x 0.62 J and takes 0.56 J,
    gives y 0.56 J and takes 0.62 J): over the run the wall's work on x and on y have opposite
    signs (+0.062 J, -0.066 J), each more than 5 times their sum (-0.0045 J, what its spring
    holds at the end)."""
    s = runs["tilted", "total"].series
    T = 1.0 / 1000.0
    work = {a: float(np.sum(np.asarray(s[f"F_e_{a}"]) * np.asarray(s[f"v_s_{a}"])) * T)
            for a in "xy"}
    assert work["x"] * work["y"] < 0
    assert min(abs(work["x"]), abs(work["y"])) > 5 * abs(work["x"] + work["y"])


def test_per_axis_energy_acts_where_total_does_not(runs):
    """On the tilted wall per-axis damps in twice as many samples as total and takes twice
    its energy (measured: 1880 vs 944 samples, 59.3 vs 26.6 mJ; asserted: 1.5x)."""
    E_total, n_total = _damper(runs["tilted", "total"])
    E_axis, n_axis = _damper(runs["tilted", "per-axis"])
    assert n_axis > 1.5 * n_total
    assert E_axis > 1.5 * E_total


def test_total_energy_does_not_depend_on_the_frame_and_per_axis_does(runs):
    """Turning the chain so the wall's normal is x: total's damper is the same (1e-9
    relative: the observer reads F . v), per-axis's changes (measured 15.2 mJ in 3817 samples
    against 59.3 mJ in 1880 tilted) and still acts in more samples than total (3817 vs 944)."""
    tilted, aligned = _damper(runs["tilted", "total"]), _damper(runs["aligned", "total"])
    assert aligned[1] == tilted[1]
    assert aligned[0] == pytest.approx(tilted[0], rel=1e-9)
    axis_tilted, axis_aligned = _damper(runs["tilted", "per-axis"]), _damper(
        runs["aligned", "per-axis"])
    assert axis_tilted[0] > 2 * axis_aligned[0]
    assert axis_aligned[1] > 2 * aligned[1]

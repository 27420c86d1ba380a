"""The compiled n-DOF kernel (`telepass.simulate`, dof 2 and 3) against the plain-Python oracle.

Short runs (0.3-0.5 s) over a 10/20 ms channel: a tilted wall with a friction floor under a
diagonal sine, a corner with friction, anisotropic and coupled devices, and the sensor,
actuator and channel non-idealities, under every preset and both energies
(`tests.oracle_nd.assert_agrees_nd`: every row to 1e-9 of its scale; measured worst 2.5e-11).
"""

import pytest
from tests.oracle_nd import assert_agrees_nd, kernel_rows
from tests.unit.nd.test_oracle_nd import _corner, _diagonal, _press

import telepass
from telepass.config.schema import PRESET_NAMES

ANISOTROPIC = {"master": {"mass": [0.64, 0.5, 0.8], "damping": [3.4, 2.0, 5.0]},
               "slave": {"mass": [0.61, 0.9, 0.4], "damping": [11.0, 6.0, 8.0]}}
COUPLED = {"master": {"inertia": [[0.64, 0.1, 0.0], [0.1, 0.5, 0.05], [0.0, 0.05, 0.8]],
                      "damping": 3.4},
           "slave": {"inertia": [[0.61, 0.0, 0.1], [0.0, 0.9, 0.0], [0.1, 0.0, 0.4]],
                     "damping": [11.0, 6.0, 8.0]}}
HARDWARE = {"sensors.position_resolution": 1e-5, "sensors.force_noise": 0.05,
            "sensors.force_bias": 0.2, "seed": 7, "channel.forward.jitter": 0.005,
            "channel.backward.loss": 0.1, "slave.max_force": [20.0, 10.0, 30.0]}
CASES = {
    "tilted-wall-dof2": _diagonal(2),
    "tilted-wall-dof3": _diagonal(3),
    "corner-friction": _corner(0.5, 2.0),
    "hardware": {**_diagonal(3), **HARDWARE},
}


@pytest.mark.parametrize("energy", ["total", "per-axis"])
@pytest.mark.parametrize("preset", PRESET_NAMES)
@pytest.mark.parametrize("case", CASES)
def test_the_kernel_agrees_with_the_nd_oracle(case, preset, energy):
    assert_agrees_nd(_press(CASES[case], **{"tdpc.energy": energy}), preset)


# Per-axis and coupled devices: the loop's rows (`kernel_rows`), the kernel alone
# (`test_simulate_takes_per_axis_masses`: the whole `telepass.simulate`).
@pytest.mark.parametrize("energy", ["total", "per-axis"])
@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_anisotropic_devices_agree(preset, energy):
    sc = _press({**_diagonal(3), **ANISOTROPIC, "tdpc.energy": energy})
    assert_agrees_nd(sc, preset, kernel_rows(sc, preset))


@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_a_coupled_inertia_agrees_under_total_energy(preset):
    """(per-axis energy refuses it.) The scalar mass of the dampers' caps and the harvest's
    floor is the inertia's smallest eigenvalue on both sides."""
    sc = _press({**_diagonal(3), **COUPLED})
    assert_agrees_nd(sc, preset, kernel_rows(sc, preset))


def test_simulate_takes_per_axis_masses():
    """FINDINGS.md 4 (fixed: the press gap takes the slowest slave loop): a per-axis mass
    runs through `telepass.simulate`, metrics included, and its rows are the oracle's."""
    sc = _press({**_diagonal(3), **ANISOTROPIC})
    result = telepass.simulate(sc, "extended")
    assert result.dof == 3 and result.metrics["norm"]["slave_path_length"] > 0.0
    assert_agrees_nd(sc, "extended")


@pytest.mark.xfail(strict=True, reason="FINDINGS.md 1: under per-axis energy with a norm "
                   "limit the kernel predicts the next period's velocity from the force "
                   "before the norm limit, not the one held")
def test_a_norm_limit_under_per_axis_energy_agrees():
    sc = _press({**_corner(0.5, 2.0), "master.max_force_norm": 8.0,
                 "tdpc.energy": "per-axis"})
    assert_agrees_nd(sc, "delayed")


@pytest.mark.parametrize("example", ["corner", "tilted-wall"])
@pytest.mark.parametrize("energy", ["total", "per-axis"])
def test_the_examples_agree_over_their_first_half_second(example, energy):
    from pathlib import Path

    path = Path(__file__).parents[3] / "examples" / f"{example}.toml"
    sc = telepass.load_scenario(str(path), {"duration": 0.5, "tdpc.energy": energy})
    assert_agrees_nd(sc, "extended")

"""The n-DOF sites' bookkeeping on hand-computed values, and what `site_parameters_nd` refuses."""

from __future__ import annotations

import pytest

from telepass.config.loading import load_scenario
from telepass.config.presets import resolve
from telepass.errors import ScenarioError
from telepass.sim.nd.build import site_parameters_nd
from telepass.sim.nd.sites import initial_state_nd, sense_nd

# a 2-DOF master of masses 0.5 and 2 kg, dampings 1 and 3 Ns/m, at 1 kHz
TWO_AXES = {"dof": 2, "master.mass": [0.5, 2.0], "master.damping": [1.0, 3.0]}


def _sensed(energy: str):
    sc = load_scenario("paper", {**TWO_AXES, "tdpc.energy": energy})
    master, _ = site_parameters_nd(sc, resolve(sc.tdpc, "extended"))
    # held (1, 2) N over a period in which the encoder moved (1e-4, -2e-4) m from rest
    state = initial_state_nd((0.0, 0.0, 0.0))._replace(first=False, F_held=(1.0, 2.0, 0.0))
    return sense_nd(master, state, (1e-4, -2e-4, 0.0), (0.0, 0.0, 0.0), (0.5, 0.0, 0.0),
                    (0.0, 0.0, 0.0))


def test_total_books_the_port_power_and_the_vector_coenergy_in_channel_0():
    p = _sensed("total")
    # v = dq / T = (0.1, -0.2) m/s
    assert p.v == pytest.approx((0.1, -0.2, 0.0), rel=1e-12)
    # eq. (7) on vectors: -(1 * 1e-4 + 2 * -2e-4) = 3e-4 J
    assert p.dH[0] == pytest.approx(3e-4, rel=1e-12) and p.dH[1:] == (0.0, 0.0)
    # eq. (11): 0.5 * 0.5 * 0.1^2 + 0.5 * 2 * 0.2^2 = 0.0025 + 0.04 J
    assert p.dK[0] == pytest.approx(0.0425, rel=1e-12) and p.dK[1:] == (0.0, 0.0)
    # eq. (12): (1 * 1e-8 + 3 * 4e-8) / 1e-3 = 1.3e-4 J
    assert p.dR[0] == pytest.approx(1.3e-4, rel=1e-12) and p.dR[1:] == (0.0, 0.0)
    assert p.E_in[0] == pytest.approx(3e-4, rel=1e-12)  # dH > 0: input


def test_per_axis_books_each_axis_in_its_channel():
    p = _sensed("per-axis")
    assert p.dH == pytest.approx((-1e-4, 4e-4, 0.0), rel=1e-12)
    assert p.dK == pytest.approx((0.0025, 0.04, 0.0), rel=1e-12)
    assert p.dR == pytest.approx((1e-5, 1.2e-4, 0.0), rel=1e-12)
    assert p.E_in == pytest.approx((0.0, 4e-4, 0.0), rel=1e-12)  # only y put energy in


def test_per_axis_is_refused_where_an_inertia_couples_the_axes():
    # a coupled inertia in place of the paper's mass (model_copy: the loader takes one of them)
    data = {"dof": 2, "tdpc.energy": "per-axis"}
    base = load_scenario("paper", data)
    master = base.master.model_copy(update={"mass": None,
                                            "inertia": [[0.64, 0.1], [0.1, 0.64]]})
    sc = base.model_copy(update={"master": master})
    with pytest.raises(ScenarioError, match=r"tdpc\.energy: 'per-axis' needs axes that do not "
                                            r"exchange energy; master\.inertia couples them"):
        site_parameters_nd(sc, resolve(sc.tdpc))


def test_state_space_controllers_are_refused_for_dof_above_1():
    sc = load_scenario("paper", {"dof": 3, "controller.type": "state-space",
                                 "controller.A": [[-1.0]], "controller.B": [[1, 0, 0, 0, 0, 0]],
                                 "controller.C": [[0.0], [0.0]],
                                 "controller.D": [[0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]]})
    with pytest.raises(ScenarioError, match=r"controller\.type: 'state-space'"):
        site_parameters_nd(sc, resolve(sc.tdpc))


def test_the_label_names_per_axis_energy():
    sc = load_scenario("paper", {"dof": 3, "tdpc.energy": "per-axis"})
    assert resolve(sc.tdpc, "extended").label == "extended+energy=per-axis"
    assert resolve(sc.tdpc, "none").label == "none"  # no balance: nothing to name
    assert resolve(load_scenario("paper", {"dof": 3}).tdpc, "extended").label == "extended"

"""The per-sample site steps (telepass.sim.sites) on hand-computed values.

Paper parameters (Table I): M_m = 0.64 kg, B_m = 3.4 Ns/m, M_s = 0.61 kg, B_s = 11 Ns/m,
Kp = 4000 N/m, Kv = 80 Ns/m, mu = 0.75, lam = 0.5; 1 kHz (T = 1 ms).
"""

import pytest

from telepass.config.loading import load_scenario
from telepass.config.presets import resolve
from telepass.sim.sites import Packet, SiteState, command, initial_state, sense, site_parameters


@pytest.fixture(scope="module")
def paper():
    sc = load_scenario("paper")
    return site_parameters(sc, resolve(sc.tdpc, "standard"))


def test_sense_books_eq7_eq11_eq12_for_the_period_that_ended(paper):
    master, _ = paper
    state = SiteState(q_prev=0.1, v_prev=0.2, F_held=2.0, H=0.0, first=False)
    p = sense(master, state, 0.1003, 0.35, -1.5, 0.0)
    dq = 0.1003 - 0.1
    assert p.q == 0.1003 and p.F == -1.5
    assert p.v == pytest.approx(0.3)  # (q - q_prev) / T
    assert p.dH == pytest.approx(-2.0 * dq)  # eq. (7): -F_held dq
    assert p.dK == pytest.approx(0.5 * 0.64 * (0.3**2 - 0.2**2))  # eq. (11)
    assert p.dR == pytest.approx(3.4 * dq**2 / 1e-3)  # eq. (12): B dq^2 / T


def test_sense_at_the_first_sample_and_with_sensor_effects():
    sc = load_scenario("paper", ["sensors.position_resolution=0.01", "sensors.force_bias=0.3"])
    master, _ = site_parameters(sc, resolve(sc.tdpc, "none"))
    p = sense(master, initial_state(0.01), 0.0123, 5.0, 1.0, 0.0)
    assert p.q == pytest.approx(0.01)  # a 0.01 m encoder reads 0.0123 m as 0.01 m
    assert p.v == 0.0  # no previous sample: at rest
    assert p.F == pytest.approx(1.3)  # bias added


def test_position_force_command_at_each_site(paper):
    master, slave = paper
    m = Packet(q=0.02, v=0.1, F=-1.0, dH=0.0, dK=0.0, dR=0.0)
    s = Packet(q=0.01, v=0.05, F=4.0, dH=0.0, dK=0.0, dR=0.0)
    _, F_m, _ = command(master, initial_state(0.0), m, s)
    _, F_s, _ = command(slave, initial_state(0.0), s, m)
    assert F_m == pytest.approx(0.5 * 4.0)  # eq. (2): lam F_e, from the slave's packet
    assert F_s == pytest.approx(4000 * (0.75 * 0.02 - 0.01) - 80 * 0.05)  # Kp (mu q_m - q_s)
    # - Kv v_s


def test_both_sites_keep_the_same_balance_and_the_master_damps(paper):
    master, slave = paper
    m = Packet(q=0.0, v=0.2, F=0.0, dH=-0.003, dK=0.0, dR=0.0)
    s = Packet(q=0.0, v=0.1, F=0.0, dH=0.001, dK=0.0, dR=0.0)
    before = SiteState(0.0, 0.0, 0.0, H=0.0, first=False)
    m_state, F_m, F_pas = command(master, before, m, s)
    s_state, _, F_pas_s = command(slave, before, s, m)
    # eq. (8): H = -0.003 + 0.001 = -0.002 J; eq. (16): d = alpha |H| = 2 Ns/m on v_m = 0.2
    assert m_state.H == s_state.H == pytest.approx(-0.002)
    assert F_pas == pytest.approx(-2.0 * 0.2)
    assert F_pas_s == 0.0  # the damper is at the master unless damper_location = "both"
    assert m_state.F_held == pytest.approx(F_m + F_pas)


def test_the_held_force_saturates_at_the_actuator_limit():
    sc = load_scenario("paper", ["actuators.max_force=5.0"])
    _, slave = site_parameters(sc, resolve(sc.tdpc, "none"))
    m = Packet(q=0.1, v=0.0, F=0.0, dH=0.0, dK=0.0, dR=0.0)
    s = Packet(q=0.0, v=0.0, F=0.0, dH=0.0, dK=0.0, dR=0.0)
    state, F_s, _ = command(slave, initial_state(0.0), s, m)
    assert F_s == pytest.approx(300.0) and state.F_held == 5.0  # Kp mu 0.1 = 300 N, held 5 N


def test_a_site_survives_the_round_trip_through_a_batch_row():
    from telepass.sim.sites import site_from_row, site_row

    sc = load_scenario("paper", ["sensors.force_noise=0.1", "tdpc.damper_location=both"])
    for site in site_parameters(sc, resolve(sc.tdpc, "extended")):
        assert site_from_row(site_row(site)) == site

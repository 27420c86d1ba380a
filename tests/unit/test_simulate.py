"""The sampled-data loop: timing convention, bookkeeping, convergence, determinism."""

import numpy as np
import pytest

import telepass
from telepass.sim.simulate import plant_substeps


@pytest.fixture(scope="module")
def paper():
    return telepass.load_scenario("paper")


@pytest.fixture(scope="module")
def standard_run(paper):
    return telepass.simulate(paper, "standard")


def test_result_has_one_value_per_sample(standard_run):
    n = 15_000 + 1  # 15 s at 1 kHz, samples k = 0 .. 15000
    for name in ("t", "q_m", "q_s", "v_m", "v_s", "F_h", "F_m", "F_s", "F_e", "F_pas", "H"):
        assert getattr(standard_run, name).shape == (n,), name
    # integer sample clock: t_k = k / 1000 exactly
    assert standard_run.t[7800] == 7.8


def test_timing_convention_energy_increment_uses_the_force_held_over_the_period(standard_run):
    # eq. (7)/(8): H(k) - H(k-1) = -(F_m + F_pas)(k-1) dq_m(k) - F_s(k-1) dq_s(k)
    r = standard_run
    dH = np.diff(r.H)
    expected = -(r.F_m + r.F_pas)[:-1] * np.diff(r.q_m) - r.F_s[:-1] * np.diff(r.q_s)
    np.testing.assert_allclose(dH, expected, rtol=0, atol=1e-15)


def test_controller_uses_backward_difference_velocity(paper, standard_run):
    # eq. (2) with v_s(k) = (q_s(k) - q_s(k-1)) fs, fs = 1000 Hz, Kp = 4000, Kv = 80, mu = 0.75
    r = standard_run
    k = np.arange(1, len(r.t))
    v_est = (r.q_s[k] - r.q_s[k - 1]) * 1000.0
    np.testing.assert_allclose(r.F_s[k], 4000.0 * (0.75 * r.q_m[k] - r.q_s[k]) - 80.0 * v_est,
                               atol=1e-9)
    # F_m = lam F_e (lam = 0.5), F_e sampled at t_k
    np.testing.assert_allclose(r.F_m, 0.5 * r.F_e)


def test_measured_velocity_option(paper):
    r = telepass.simulate(telepass.load_scenario(paper, ["sensors.velocity=measured"]), "none")
    np.testing.assert_allclose(r.F_s, 4000.0 * (0.75 * r.q_m - r.q_s) - 80.0 * r.v_s, atol=1e-9)


@pytest.mark.parametrize("controller", ["position-force", "position-position"])
def test_standard_balance_equals_actuator_work_integrated_in_the_plant(controller):
    # eq. (8) is minus the work of both actuators on their devices; W_m, W_s come from the RK4
    # plant states, an independent integration of F v dt.
    sc = telepass.load_scenario("paper", [f"controller.type={controller}", "tdpc.alpha=0"])
    r = telepass.simulate(sc, "standard")
    assert not r.diverged
    np.testing.assert_allclose(r.H, -(r.W_m + r.W_s), rtol=0, atol=1e-9)


def test_full_compensation_equals_the_two_port_energy_of_eq4():
    # eq. (9)-(12), (15): with device dynamics and full compensation the balance estimates the
    # energy put in at the human and environment ports, W_h + (lam/mu) W_e, to the
    # discretisation error of eq. (11)-(12) (measured 1e-4 J of 3.8 J over 15 s).
    r = telepass.simulate(telepass.load_scenario("free-space"), "extended-full")
    ref = r.W_h + (0.5 / 0.75) * r.W_e
    assert np.abs(r.H - ref).max() < 1e-3 * np.abs(ref).max()


def test_refining_the_plant_step_changes_q_s_by_less_than_a_micrometre(paper):
    base = telepass.simulate(paper)
    fine = telepass.simulate(telepass.load_scenario("paper", ["integrator.substeps=8"]))
    assert plant_substeps(fine.scenario) == 4 * plant_substeps(paper)
    assert np.abs(base.q_s - fine.q_s).max() < 1e-6


def test_same_scenario_same_bits(paper):
    a, b = telepass.simulate(paper), telepass.simulate(paper)
    for name, array in a.arrays().items():
        assert np.array_equal(array, getattr(b, name)), name


def test_stiff_wall_gets_more_plant_substeps(paper):
    stiff = telepass.load_scenario("paper", ["environment.segments.1.stiffness=1e7"])
    # sqrt(1e7 / 0.61) = 4049 rad/s; 4049 * 1e-3 / 0.05 -> 81 RK4 steps per period
    assert plant_substeps(stiff) == 81


def test_a_diverging_run_stops_and_is_reported():
    # kp = 1e6 on a 0.61 kg slave sampled at 1 kHz is far beyond the sampled-data limit
    sc = telepass.load_scenario("paper", ["controller.kp=1e6"])
    r = telepass.simulate(sc, "none")
    assert r.diverged and r.metrics["diverged"]
    assert r.metrics["diverged_at"] == pytest.approx(r.t[-1] + 1e-3)
    assert len(r.t) < 15_001
    assert all(np.isfinite(a).all() for a in r.arrays().values())


def test_tdpc_argument_must_be_a_preset(paper):
    with pytest.raises(telepass.ScenarioError, match="unknown preset 'bogus'"):
        telepass.simulate(paper, "bogus")


def test_to_csv_and_plot(tmp_path, standard_run):
    path = standard_run.to_csv(tmp_path / "ts.csv")
    header = path.read_text().splitlines()[0]
    assert header.startswith("t [s],q_m [m],q_s [m]")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, 9], standard_run.F_pas)  # full precision
    standard_run.plot(tmp_path / "fig.png")
    assert (tmp_path / "fig.png").read_bytes()[:4] == b"\x89PNG"

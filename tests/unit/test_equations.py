"""One hand-computed value per equation of the paper (numbers worked out in the comments)."""

import numpy as np
import pytest
from tests.reference_kernel import controller_forces

from telepass.config.presets import ALWAYS, NEVER, WHEN_NEGATIVE
from telepass.config.schema import Controller
from telepass.controllers.gains import gain_matrix
from telepass.sim.models import device_acceleration
from telepass.sim.tdpc import (
    actuator_energy,
    balance_update,
    kinetic_coenergy,
    modulated_damping,
    viscous_dissipation,
)

PF = Controller(type="position-force", kp=4000.0, kv=80.0, position_scale=0.75, force_scale=0.5)


def test_eq1_device_acceleration():
    # M q'' + B q' = F: with M = 0.64 (Table I), B = 3.4, v = 0.5, F = 2.0:
    # q'' = (2.0 - 3.4 * 0.5) / 0.64 = 0.3 / 0.64 = 0.46875
    assert device_acceleration(0.64, 3.4, 0.5, 2.0) == pytest.approx(0.46875)


def test_eq2_position_force():
    # F_m = lam F_e = 0.5 * 3 = 1.5 N
    # F_s = Kp (mu q_m - q_s) - Kv v_s = 4000 (0.75 * 0.1 - 0.07) - 80 * 0.2 = 20 - 16 = 4 N
    G = gain_matrix(PF)
    F_m, F_s = controller_forces(G, 0.1, 0.07, 9.9, 0.2, 7.7, 3.0)
    assert F_m == pytest.approx(1.5)
    assert F_s == pytest.approx(4.0)


def test_reflected_position_position_reflects_the_slave_coupling_force():
    # Same slave PD as eq. (2): F_s = 4 N (see above); F_m = -lam F_s = -2 N (the usual
    # position-position: tests/unit/test_controller_types.py)
    G = gain_matrix(PF.model_copy(update={"type": "position-position-reflected"}))
    F_m, F_s = controller_forces(G, 0.1, 0.07, 9.9, 0.2, 7.7, 3.0)
    assert F_s == pytest.approx(4.0)
    assert F_m == pytest.approx(-2.0)


def test_eq7_actuator_energy():
    # -F dq = -(2 N)(0.003 m) = -0.006 J: the controller gave 6 mJ to the device
    assert actuator_energy(2.0, 0.003) == pytest.approx(-0.006)


def test_eq11_kinetic_coenergy():
    # M v^2 / 2 = 0.61 * 0.4^2 / 2 = 0.0488 J
    assert kinetic_coenergy(0.61, 0.4) == pytest.approx(0.0488)


def test_eq12_viscous_dissipation():
    # B dq^2 / T = 11 * (0.002)^2 / 0.001 = 0.044 J
    assert viscous_dissipation(11.0, 0.002, 0.001) == pytest.approx(0.044)


def test_eq8_standard_balance_sums_both_actuators():
    # H = 0.1 + (-0.03) + (-0.02) = 0.05; dynamics and dissipation ignored
    H = balance_update(0.1, -0.03, -0.02, 5.0, 5.0, 5.0, 5.0, False, NEVER, NEVER, 1.0)
    assert H == pytest.approx(0.05)


def test_eq10_device_dynamics_and_eq15_scaling():
    # master: dH_m + dK_m + dR_m = -0.03 + 0.01 + 0.004 = -0.016
    # slave, weighed by lam/mu = 0.5/0.75: (-0.02 + 0.005 + 0.03) * 2/3 = 0.01
    # H = 0.1 - 0.016 + 0.01 = 0.094
    H = balance_update(0.1, -0.03, -0.02, 0.01, 0.005, 0.004, 0.03, True, ALWAYS, ALWAYS,
                       0.5 / 0.75)
    assert H == pytest.approx(0.094)


def test_section_vb_when_negative_dissipation_only_rescues_a_negative_balance():
    # positive before dissipation (0.1 - 0.03 = 0.07): dR_m is not added
    assert balance_update(0.1, -0.03, 0.0, 0.0, 0.0, 0.5, 0.0, True, WHEN_NEGATIVE, NEVER,
                          1.0) == pytest.approx(0.07)
    # negative before dissipation (0.01 - 0.03 = -0.02): dR_m = 0.05 is added -> 0.03
    assert balance_update(0.01, -0.03, 0.0, 0.0, 0.0, 0.05, 0.0, True, WHEN_NEGATIVE, NEVER,
                          1.0) == pytest.approx(0.03)


def test_eq16_modulated_damper():
    # H = -0.002 J, alpha = 1000: d = 2 Ns/m; no damping while H >= 0; capped at d_max
    assert modulated_damping(-0.002, 1000.0, np.inf) == pytest.approx(2.0)
    assert modulated_damping(0.0, 1000.0, np.inf) == 0.0
    assert modulated_damping(0.3, 1000.0, np.inf) == 0.0
    assert modulated_damping(-0.002, 1000.0, 1.5) == pytest.approx(1.5)

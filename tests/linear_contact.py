"""The linearised chain in contact, written out by hand from eq. (1) and (2): the oracle the
physical contact verdicts are checked against.

With the operator gripping the master (spring K_h, damper B_h to a still set-point) and the
slave held against a spring wall K_e, the P-F chain is linear: state (q_m, v_m, q_s, v_s),
  M_m a_m = -K_h q_m - (B_m + B_h) v_m + lam K_e (q_w - q_s)         (F_m = lam F_e)
  M_s a_s = K_e (q_w - q_s) + K_p (mu q_m - q_s) - (B_s + K_v) v_s
(constant terms dropped: they move the equilibrium, not the poles). A pole in the right half
plane means a growing oscillation; one that grows at least tenfold within a press (1.2 s in
these scenarios: rate > ln 10 / 1.2 s = 1.9 /s) must show as bouncing. The converse does not
hold: contact is unilateral, and with force feedback an impact can throw a light master back
and start a limit cycle of flights and impacts that the in-contact model, however damped, does
not see (the Phantom-like eval has such points, e.g. K_e = 36 kN/m, mu*lam = 0.11, -21 /s).
"""

import numpy as np

from telepass.config.schema import Scenario


def growth_rate(scenario: Scenario, K_e: float, mu_lambda: float) -> float:
    """Largest real part [1/s] of the poles of the gripped P-F chain on a wall K_e."""
    m, s, c, h = scenario.master, scenario.slave, scenario.controller, scenario.human
    mu = c.position_scale
    lam = mu_lambda / mu
    A = np.zeros((4, 4))
    A[0, 1] = A[2, 3] = 1.0
    A[1] = [-h.stiffness / m.mass, -(m.damping + h.damping) / m.mass, -lam * K_e / m.mass, 0.0]
    A[3] = [c.kp * mu / s.mass, 0.0, -(K_e + c.kp) / s.mass, -(s.damping + c.kv) / s.mass]
    return float(np.linalg.eigvals(A).real.max())


VISIBLE_GROWTH = 2.0  # 1/s: tenfold within a 1.2 s press


def check_map_against_linear_model(scenario: Scenario, report: dict) -> int:
    """Assert that every map point whose mode grows visibly is unstable; returns their number."""
    m = report["map"]
    growing = 0
    for a, ml in enumerate(m["mu_lambda"]):
        for b, ke in enumerate(m["ke"]):
            rate, verdict = growth_rate(scenario, ke, ml), m["verdicts"][a][b]
            if rate > VISIBLE_GROWTH:
                growing += 1
                assert verdict in ("bouncing", "diverged"), (ke, ml, rate, verdict)
    return growing

"""The shared names of the n-DOF run: signal rows and the kron form of the gain matrix."""

import numpy as np

from telepass.config.loading import load_scenario
from telepass.controllers.gains_nd import block, couples, gain_matrix_nd, sensitivity_nd
from telepass.sim.signals import SIGNALS
from telepass.sim.signals_nd import axis_names, meaning, signal_names, unit


def test_signal_rows_begin_with_the_1dof_table():
    assert signal_names(1) == SIGNALS
    names = signal_names(2)
    assert names[:len(SIGNALS)] == SIGNALS
    # 10 vector signals x 2 axes, nothing per axis for the energies under "total"
    assert names[len(SIGNALS):len(SIGNALS) + 3] == ("q_m_x", "q_m_y", "q_s_x")
    assert len(axis_names(2)) == 20 and len(axis_names(3, per_axis=True)) == 30 + 33
    assert unit("F_pas_s_z") == "N" and unit("margin_m_y") == "J"
    assert meaning("q_s_y").endswith("y axis")


def test_kron_gains_on_the_paper():
    sc = load_scenario("paper", ["dof=3"])
    G = gain_matrix_nd(sc)
    # the paper's slave row: F_s = Kp (mu q_m - q_s) + Kv (mu v_m - v_s), Table I:
    # Kp = 4000 N/m, mu = 0.75 -> 3000 on q_m, -4000 on q_s, on each axis alone
    assert (block(G, 1, "q_m") == 3000.0 * np.eye(3)).all()
    assert block(G, 1, "q_s")[2, 2] == -4000.0 and block(G, 1, "q_s")[0, 1] == 0.0
    # eq. (2): the damping Kv = 80 Ns/m acts on v_s alone, so S = 3000 N/m * 1 ms = 3 Ns/m
    S = sensitivity_nd(sc)
    assert S[0, 0] == 3.0 and S[1, 1] == 3.0 and S[0, 1] == 0.0
    assert block(G, 1, "v_s")[1, 1] == -80.0
    assert couples(sc) is None


def test_dof2_leaves_z_empty():
    G = gain_matrix_nd(load_scenario("paper", ["dof=2"]))
    assert not G[2::3].any() and not G[:, 2::3].any()

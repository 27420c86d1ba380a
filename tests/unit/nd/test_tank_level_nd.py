"""Two-layer's derived tank level H_d on dof > 1 with per-axis position scales (review of
issue 24: a list `position_scale` crashed the load under any delayed preset)."""

import math

from telepass.config.loading import load_scenario
from telepass.config.schema import TANK_BASE, round_trip, setpoint_speed


def test_tank_level_takes_mu_along_the_sines_direction():
    sc = load_scenario("paper", {"dof": 3, "channel.delay": 0.02, "tdpc.preset": "two-layer",
                                 "controller.position_scale": [0.5, 0.6, 0.4]})
    # the sine runs along x (default direction): mu_x = 0.5; H_d = TANK_BASE + 1/2 b_s
    # (mu_x A omega)^2 t_rt with the paper's b_s and its 0.04 s round trip
    expected = (TANK_BASE + 0.5 * sc.slave.damping * (0.5 * setpoint_speed(sc)) ** 2
                * round_trip(sc))
    assert math.isclose(sc.tdpc.tank_levels[0], expected, rel_tol=1e-12)
    assert round_trip(sc) == 0.04


def test_scalar_scale_gives_the_1dof_level_bit_for_bit():
    one = load_scenario("paper", {"channel.delay": 0.05})
    three = load_scenario("paper", {"channel.delay": 0.05, "dof": 3})
    assert one.tdpc.tank_levels == three.tdpc.tank_levels

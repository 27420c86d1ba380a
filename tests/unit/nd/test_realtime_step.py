"""The n-DOF step API: two `SiteND`s and two simulated n-DOF devices stepped sample by sample,
datagrams (version 4) as bytes, equal to the offline n-DOF kernel (`telepass.simulate`) bit
for bit; the n-DOF safety layer on norms (expected values by hand)."""

import math

import numpy as np
import pytest

from telepass.config.loading import load_scenario
from telepass.realtime.devices_nd import MeasurementND
from telepass.realtime.rehearse_nd import rehearse_nd
from telepass.realtime.site import Limits, StepOrderError
from telepass.realtime.site_nd import SiteND, site_pair_nd
from telepass.sim.simulate import simulate

SHORT = {"duration": 1.0, "environment.segments.1.start": 0.5}
# the operator moves along -x from the start (phase pi) onto a wall 2 cm away, tilted in x-y
TILTED = {**SHORT, "dof": 3, "environment.wall_normal": [0.8, 0.6, 0.0],
          "environment.wall_position": -0.02, "human.setpoint.phase": math.pi}
DELAYED = {**TILTED, "channel.delay": 0.01, "channel.jitter": 0.002, "channel.loss": 0.1}


def _equal_to_the_kernel(changes: dict, tdpc: str):
    sc = load_scenario("paper", changes)
    signals, info = rehearse_nd(sc, tdpc)
    offline = simulate(sc, tdpc)
    assert info["n_valid"] == sc.n_samples + 1
    for name, values in signals.items():
        assert np.array_equal(values, offline.series[name]), name
    return sc, signals, info


@pytest.mark.parametrize("tdpc", ["standard", "extended"])
def test_a_tilted_wall_in_3d_is_the_kernel_bit_for_bit(tdpc):
    sc, signals, _ = _equal_to_the_kernel(TILTED, tdpc)
    # the wall is tilted: the slave is pushed off the x axis, so y moves and z stays at 0
    assert np.abs(signals["q_s_y"]).max() > 1e-4 and not signals["F_e_z"].any()


def test_a_delayed_lossy_channel_is_the_kernel_bit_for_bit():
    # lost packets make gaps: the receiver sums their per-channel increments from the windows
    _, _, info = _equal_to_the_kernel(DELAYED, "delayed")
    assert info["slave"]["approximated"] == 0 and info["master"]["accepted"] > 0


def test_per_axis_energy_and_two_axes_are_the_kernel_bit_for_bit():
    _equal_to_the_kernel({**TILTED, "tdpc.energy": "per-axis"}, "standard")
    planar = {**TILTED, "dof": 2, "environment.wall_normal": [0.8, 0.6]}
    sc, signals, _ = _equal_to_the_kernel(planar, "two-layer")
    assert "q_m_z" not in signals and sc.dof == 2


def _site(master: bool = True, **limits) -> SiteND:
    return SiteND.from_scenario(load_scenario("paper", TILTED), master, "none",
                                limits=Limits(**limits))


def test_the_force_limit_keeps_the_direction():
    # the slave (eq. 2: Kp (mu q_m - q_s) + Kv (mu v_m - v_s)) displaced to (3, 4, 0) mm
    # from the master held at rest: its command points along -(0.6, 0.8, 0); limited to 1 N
    # the written force is that unit vector (the paper sets no actuator limit of its own)
    site = _site(False, max_force=1.0)
    site.sense(MeasurementND((0.003, 0.004, 0.0), (0.0,) * 3, (0.0,) * 3))
    cmd = site.command()
    assert abs(math.hypot(*cmd.F_held) - 1.0) > 1.0  # far beyond the limit
    assert cmd.force == pytest.approx((-0.6, -0.8, 0.0), abs=1e-15)
    assert site.events.force_limited == 1 and cmd.safe == ""


def _two_samples(site: SiteND):
    """At rest, then displaced by (0.3, 0.4, 0) mm: the site's velocity estimate points
    along (0.6, 0.8, 0) (the paper's devices measure no velocity: q is differentiated)."""
    site.sense(MeasurementND((0.0,) * 3))
    site.command()
    site.sense(MeasurementND((0.0003, 0.0004, 0.0)))
    return site.command()


def test_the_velocity_limit_is_on_the_norm():
    free = _site()
    assert _two_samples(free).safe == ""
    v = np.array(free.packet[3:6])
    assert v[0] > 0 and v[1] > 0 and v[2] == 0
    # a limit above each component of the estimate and below its norm acts
    limit = 0.5 * (np.max(np.abs(v)) + np.linalg.norm(v))
    cmd = _two_samples(_site(max_velocity=float(limit)))
    assert cmd.safe == "velocity" and cmd.force == (0.0, 0.0, 0.0)


def test_a_non_finite_reading_is_refused_and_the_order_is_checked():
    site = _site()
    assert site.sense(MeasurementND((0.0, math.nan, 0.0))) is None
    cmd = site.command()
    assert cmd.safe == "non-finite" and cmd.force == (0.0, 0.0, 0.0)
    with pytest.raises(StepOrderError):
        site.command()


def test_a_pair_shares_its_key_and_refuses_a_1dof_peer():
    sc = load_scenario("paper", TILTED)
    master, slave = site_pair_nd(sc, "standard")
    assert master.key == slave.key and master.axes == 3
    assert len(master.sense(MeasurementND((0.0,) * 3, (0.0,) * 3))) == master.sender.layout.size(
        0)  # sample 0: no window entries yet
    from telepass.realtime.site import MasterSite

    one = MasterSite(load_scenario("paper"), key=master.key)
    from telepass.realtime.devices import Measurement

    slave.sense(MeasurementND((0.0,) * 3, (0.0,) * 3))
    slave.receive(one.sense(Measurement(0.0, 0.0, 0.0)))
    assert slave.receiver.wrong_version == 1 and slave.command().held == -1


def test_a_further_wall_with_friction_is_the_kernel_bit_for_bit():
    # a plane tilted in x, y and z with Coulomb and viscous friction, 1 cm before the paper
    # wall: the simulated slave device has every wall of the n-DOF plant
    wall = {"type": "plane", "normal": [1.0, 0.5, 0.2], "offset": -0.01, "stiffness": 2000.0,
            "damping": 5.0, "friction_viscous": 2.0, "friction_coulomb": 0.3,
            "friction_velocity": 1e-3}
    _, signals, _ = _equal_to_the_kernel({**TILTED, "environment.walls": [wall]}, "extended")
    assert np.abs(signals["F_e_z"]).max() > 0.0  # the further wall pushes along z too

"""The human set-point: the shared table and the kernel's own evaluation agree bit for bit;
the table is read-only, shared, and bounded in size."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from tests.reference_kernel import reference_inputs, run_kernel

import telepass
from telepass.config.presets import resolve
from telepass.config.schema import ConstantSetpoint, SineSetpoint
from telepass.sim import setpoints
from telepass.sim.setpoints import (
    TABLE_MAX_BYTES,
    setpoint_parameters,
    setpoint_stage,
    setpoint_table,
    stage_count,
    table_bytes,
)
from telepass.sim.signals import SIGNALS


def test_sine_setpoint_and_rate():
    sp = SineSetpoint(type="sine", amplitude=0.4, frequency=0.16)
    # 1 sample of 1.5625 s, one RK4 step: stages at 0, 0.78125, 1.5625 s. At a quarter period
    # t = 1/(4 * 0.16) = 1.5625 s: x_d = 0.4, rate 0; at t = 0: x_d = 0, rate 0.4 * 2 pi 0.16
    table = setpoint_table(sp, 1 / 1.5625, 1, 1)
    assert table[0, [0, 2]] == pytest.approx([0.0, 0.4])
    assert table[1, [0, 2]] == pytest.approx([0.4 * 2 * np.pi * 0.16, 0.0], abs=1e-12)
    constant = setpoint_table(ConstantSetpoint(type="constant", position=0.1), 1.0, 1, 1)
    assert constant.tolist() == [[0.1, 0.1, 0.1], [0.0, 0.0, 0.0]]


def _computed(sp, sample_rate, n_samples, n_sub):
    """What the kernel computes without a table, at every stage."""
    human = np.concatenate([[20.0, 4.0], setpoint_parameters(sp)])
    return np.array([setpoint_stage(None, human, i, n_sub, sample_rate)
                     for i in range(stage_count(n_samples, n_sub))]).T


sines = st.builds(SineSetpoint, type=st.just("sine"),
                  amplitude=st.floats(-2, 2), frequency=st.floats(0, 50),
                  phase=st.floats(-1e3, 1e3), offset=st.floats(-1, 1))


@given(sp=sines, sample_rate=st.sampled_from([100.0, 1000.0, 1234.5, 4096.0]),
       n_sub=st.integers(1, 7))
def test_the_kernels_own_setpoint_equals_the_table_bit_for_bit(sp, sample_rate, n_sub):
    n_samples = 300
    table = setpoint_table(sp, sample_rate, n_samples, n_sub)
    assert np.array_equal(_computed(sp, sample_rate, n_samples, n_sub), table)


def _with_table(args, table):
    """The kernel's arguments with set-point table `table` (None: computed in the kernel)."""
    args = list(args)
    args[3] = table
    return args


@pytest.mark.parametrize("overrides", [
    {},
    {"human.setpoint.frequency": 3.7, "human.setpoint.phase": 2.0, "sample_rate": 1234.5},
    {"environment.segments.1.stiffness": 2e6},  # 37 RK4 steps per period
    {"human.setpoint": {"type": "constant", "position": -0.3}},
])
@pytest.mark.parametrize("preset", ["none", "extended"])
def test_a_run_without_the_table_is_bit_identical(overrides, preset):
    sc = telepass.load_scenario("paper", {"duration": 9.0, **overrides})
    args = reference_inputs(sc, resolve(sc.tdpc, preset))
    table = setpoints._cached_table(sc.human.setpoint, sc.sample_rate, sc.n_samples, args[-2])
    with_table, without = (np.zeros((len(SIGNALS), sc.n_samples + 1)) for _ in range(2))
    assert run_kernel(*_with_table(args, table), with_table) == run_kernel(
        *_with_table(args, None), without)
    assert np.array_equal(with_table, without)
    assert np.abs(with_table[0]).max() > 0.01  # the master moved


def test_the_table_is_read_only_and_shared():
    sc = telepass.load_scenario("paper")
    a = reference_inputs(sc, resolve(sc.tdpc, "none"))[3]
    b = reference_inputs(sc, resolve(sc.tdpc, "extended"))[3]
    assert a is b
    assert not a.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        a[0, 0] = 1.0


def test_a_table_over_the_limit_is_not_made():
    per_sample = 2 * 2 * 8  # (x_d, rate) at two stages per period with one RK4 step
    fits = (TABLE_MAX_BYTES - 16) // per_sample
    assert table_bytes(fits, 1) == 2 * stage_count(fits, 1) * 8 <= TABLE_MAX_BYTES
    assert table_bytes(fits + 1, 1) == 0
    sp = SineSetpoint(type="sine", amplitude=0.4, frequency=0.16)
    assert setpoint_table(sp, 1000.0, fits + 1, 1) is None
    assert setpoint_table(sp, 1000.0, fits, 1).shape == (2, stage_count(fits, 1))


def test_the_cache_holds_a_bounded_number_of_tables():
    setpoints._cached_table.cache_clear()
    for i in range(3 * setpoints.CACHED_TABLES):
        sp = SineSetpoint(type="sine", amplitude=0.4, frequency=0.1 + i)
        setpoint_table(sp, 1000.0, 100, 2)
    assert setpoints._cached_table.cache_info().currsize == setpoints.CACHED_TABLES
    assert setpoints.CACHED_TABLES * TABLE_MAX_BYTES <= 64 * 2**20

"""Every record that crosses into compiled code round-trips every field, by name, through
every converter derived from it (`telepass.sim.records`): batch, real time, devices, metrics.

Each check marks one field at a time (every other field at a base value) and compares what
comes back by name, so a converter that drops, swaps or misreads a field fails on that field.
"""

from __future__ import annotations

import math
import struct
from typing import NamedTuple

import numpy as np
import pytest

from telepass.config.loading import load_scenario
from telepass.config.presets import resolve
from telepass.metrics import contact, summary
from telepass.metrics.contact import VERDICTS, ContactParams
from telepass.metrics.summary import (
    PHASE_FIELDS,
    RUN_FIELDS,
    SEGMENT_FIELDS,
    SummaryParams,
    flatten,
    metrics_dict,
    row_length,
)
from telepass.realtime import codec, step
from telepass.realtime.devices import Measurement, SimulatedDevice
from telepass.sim import loop, records
from telepass.sim import plant as plant_module
from telepass.sim.batch import batch_inputs, run_records
from telepass.sim.plant import Plant, PlantState, plant_at, plant_from_row
from telepass.sim.records import Vec, fields, from_row, stack, to_row, width
from telepass.sim.simulate import plant, site_inputs
from telepass.sim.sites import Packet, SiteParams, SiteState, site_from_row, site_row


def _base(f):
    return {"float": 0.0, "int": 0, "bool": False, "vec": (0.0,) * f.width,
            "array": np.zeros(1)}[f.kind]


def _mark(f, i):
    """A value of field `f` (the i-th) that no other field holds."""
    x = 1.25 + i
    return {"float": x, "int": 2, "bool": True, "vec": tuple(x + 0.01 * j for j in range(f.width)),
            "array": x + np.arange(i + 2.0)}[f.kind]


def marked(cls):
    """(field name, a `cls` record with that field marked and every other at its base)."""
    layout = fields(cls)
    for i, f in enumerate(layout):
        yield f.name, cls(*(_mark(g, i) if g is f else _base(g) for g in layout))


def assert_same_by_name(expected, got, context="", strict=True):
    """Every field equal by name (`strict`: and of the same Python type)."""
    assert type(got) is type(expected), context
    for name in type(expected)._fields:
        a, b = getattr(expected, name), getattr(got, name)
        if isinstance(a, np.ndarray):
            assert np.array_equal(a, b), f"{context}: {name}"
        else:
            assert a == b and (type(a) is type(b) or not strict), f"{context}: {name}: {a!r}, {b!r}"


def check(cls, there_and_back):
    for name, record in marked(cls):
        assert_same_by_name(record, there_and_back(record), f"{cls.__name__} marked {name}")


ROW_RECORDS = [SiteParams, SiteState, Packet, Measurement, PlantState, SummaryParams,
               ContactParams]


@pytest.mark.parametrize("cls", [*ROW_RECORDS, Plant], ids=lambda c: c.__name__)
def test_the_python_row_round_trips(cls):
    arrays = records.arrays(cls)
    check(cls, lambda r: from_row(cls, to_row(r), *(getattr(r, n) for n in arrays)))


@pytest.mark.parametrize("cls, read", [(SiteParams, site_from_row), (SiteState, step._state),
                                       (Packet, step._packet), (Packet, loop._packet),
                                       (Measurement, step._measurement),
                                       (PlantState, plant_module._read_state),
                                       (SummaryParams, summary._summary),
                                       (ContactParams, contact._contact)],
                         ids=lambda x: getattr(x, "__name__", ""))
def test_compiled_readers_round_trip(cls, read):
    check(cls, lambda r: read(to_row(r)))


@pytest.mark.parametrize("cls, write", [(SiteState, step._store_state),
                                        (Packet, step._store_packet), (Packet, loop._store),
                                        (PlantState, plant_module._store_state)],
                         ids=lambda x: getattr(x, "__name__", ""))
def test_compiled_writers_round_trip(cls, write):
    def there_and_back(record):
        row = np.full(width(cls), np.nan)
        write(row, record)
        return from_row(cls, row)
    check(cls, there_and_back)


def test_the_plant_round_trips_through_its_row_and_the_batch_stack():
    check(Plant, lambda p: plant_from_row(to_row(p), *(getattr(p, n)
                                                       for n in records.arrays(Plant))))
    plants = [p for _, p in marked(Plant)]
    rows, arrays, lengths = stack(plants)
    for i, p in enumerate(plants):
        assert_same_by_name(p, plant_at(rows, arrays, lengths, i), f"batch run {i}")


def test_the_batch_inputs_give_back_every_runs_records():
    sc = load_scenario("paper", ["sensors.force_noise=0.1", "tdpc.damper_location=both",
                                 "master.initial_position=0.001"])
    runs = [(sc, "extended"), (load_scenario("paper"), "delayed"),
            (load_scenario("paper", ["environment.segments=[{start=0.0, stiffness=100.0}]"]),
             "none")]
    b = batch_inputs(runs)
    for r, (scenario, preset) in enumerate(runs):
        expected = site_inputs(scenario, resolve(scenario.tdpc, preset))[:7]
        for want, got in zip(expected, run_records(b, r), strict=True):
            assert_same_by_name(want, got, f"run {r}", strict=False)


def test_a_simulated_device_holds_every_plant_field():
    sc = load_scenario("paper", ["master.initial_position=0.002"])
    for master in (True, False):
        dev = SimulatedDevice.from_scenario(sc, master)
        assert_same_by_name(plant(sc), plant_from_row(dev._f, *dev._arrays), strict=False)


def test_the_real_time_state_matches_the_offline_command_field_by_field():
    from telepass.sim.sites import command, initial_state, sense, site_parameters

    sc = load_scenario("paper", ["sensors.force_noise=0.1"])
    for p in site_parameters(sc, resolve(sc.tdpc, "delayed")):
        s0 = initial_state(0.0)
        own = sense(p, s0, 0.01, 0.2, 1.5, 0.3)
        other = Packet(0.02, 0.1, -0.5, 0.001, 0.002, 0.0005, 0.01, 0.004)
        state, packet, out = step.state_row(s0), np.zeros(step.PACKET_FIELDS), np.zeros(3)
        step.sense_into(site_row(p), state, to_row(Measurement(0.01, 0.2, 1.5, 0.3)), packet)
        assert_same_by_name(own, from_row(Packet, packet))
        step.command_into(site_row(p), state, packet, to_row(other), out)
        s1, F, F_pas = command(p, s0, own, other)
        assert_same_by_name(s1, step.state_of(state))
        assert tuple(out) == (F, F_pas, s1.F_held)


def test_the_summary_parameters_are_their_two_rows():
    sc = load_scenario("paper", ["channel.delay=0.05"])
    params = summary.summary_parameters(sc)
    n = width(SummaryParams)
    assert from_row(SummaryParams, params[:n]).delay == 50
    assert from_row(ContactParams, params[n:]) == ContactParams(
        contact.default_press_gap(sc), sc.contact.rebound_fraction, sc.contact.rebound_floor,
        sc.contact.decay_ratio)


def test_the_metric_row_reaches_its_dict_field_by_field():
    sc = load_scenario("paper")
    n_seg = len(sc.environment.segments)
    row = 1.0 + np.arange(row_length(n_seg), dtype=float)  # a distinct value in each column
    verdicts = len(RUN_FIELDS) + len(SEGMENT_FIELDS) * np.arange(n_seg)
    row[verdicts] = 1 + np.arange(n_seg)  # a verdict column holds a code
    flat = flatten(metrics_dict(row, sc))
    for i, name in enumerate(RUN_FIELDS):
        if name == "diverged":
            assert flat[name] is True
        else:
            assert flat[name] == row[i], name
    for s in range(n_seg):
        for j, name in enumerate(SEGMENT_FIELDS):
            value = row[len(RUN_FIELDS) + len(SEGMENT_FIELDS) * s + j]
            key = f"segments.{s}.{name}"
            assert flat[key] == (VERDICTS[int(value)] if name == "verdict" else value), key
    assert {f"free.{f}" for f in PHASE_FIELDS} <= set(SEGMENT_FIELDS)


def test_the_metric_columns_name_the_summarise_row():
    from telepass.metrics.summary import PHASE, RUN, SEG

    assert [getattr(RUN, n.replace(".", "_")) for n in RUN_FIELDS] == list(range(len(RUN_FIELDS)))
    assert [getattr(SEG, n.replace(".", "_")) for n in SEGMENT_FIELDS] == list(
        range(len(SEGMENT_FIELDS)))
    assert SEG.contact_duration - SEG.free_duration == len(PHASE_FIELDS) and PHASE.duration == 0


def test_the_wire_payload_carries_every_packet_field():
    # a new Packet field changes the datagram: telepass.realtime.codec must be versioned for it
    assert codec._BODY.size == struct.calcsize("<d") * (width(Packet) + 3)


# The generator itself: a converter that misses a field is caught, a new field needs no edit.

class _Toy(NamedTuple):
    a: float
    flag: bool
    v: Vec[3]
    n: int


def test_a_converter_that_misses_or_swaps_a_field_is_caught():
    good = records.reader(_Toy)
    check(_Toy, lambda r: good(to_row(r)))

    def dropped(r):  # reads `n` as its base: the kind of slip a hand-written reader makes
        row = to_row(r)
        return _Toy(row[0], row[1] != 0.0, (row[2], row[3], row[4]), 0)

    def swapped(r):
        row = to_row(r)
        return _Toy(row[0], row[1] != 0.0, (row[3], row[2], row[4]), int(row[5]))

    for broken in (dropped, swapped):
        with pytest.raises(AssertionError):
            check(_Toy, broken)


def test_a_new_field_is_one_edit_to_the_record():
    grown = NamedTuple("GrownState", [(f, SiteState.__annotations__[f])
                                      for f in SiteState._fields] + [("new", "float")])
    assert width(grown) == width(SiteState) + 1
    read, write = records.reader(grown), records.writer(grown)
    check(grown, lambda r: read(to_row(r)))
    check(grown, lambda r: (lambda row: (write(row, r), from_row(grown, row))[1])(
        np.zeros(width(grown))))


def test_a_field_of_another_kind_or_a_wrong_default_is_refused():
    class Bad(NamedTuple):
        x: str

    class Short(NamedTuple):
        v: Vec[3] = (0.0, 0.0)

    for cls in (Bad, Short):
        with pytest.raises(TypeError, match=cls.__name__):
            fields(cls)
    with pytest.raises(ValueError, match="xc"):
        to_row(SiteState(0.0, 0.0, 0.0, 0.0, True, xc=(0.0,)))
    assert math.isnan(from_row(Measurement, to_row(Measurement(0.1))).v)


def test_compiled_records_have_every_field_inside_compiled_code():
    # numba does not fill a NamedTuple's defaults: a record built with fewer values would lack
    # fields inside compiled code and regain them only when returned to Python
    from telepass.sim.sites import at_rest, initial_state

    for make, cls in ((initial_state, SiteState), (at_rest, Packet)):
        make(0.0)
        (signature,) = make.nopython_signatures
        assert len(signature.return_type) == len(cls._fields), cls.__name__


def test_a_held_packet_keeps_every_field_but_the_energy_it_books():
    for name, p in marked(Packet):
        assert_same_by_name(p._replace(dH=7.0, dK=8.0, dR=9.0), loop._booked(p, 7.0, 8.0, 9.0),
                            f"Packet marked {name}")
    with pytest.raises(TypeError, match="no field"):
        records.replacer(Packet, ("dX",))

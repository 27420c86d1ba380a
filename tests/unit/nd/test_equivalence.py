"""The n-DOF run against the 1-DOF kernel (nd-spec.md "Equivalences" 2 and 3).

2. The paper's scenario with `dof = 3` (or 2) moves along x only (the default set-point
   direction and wall normal [1, 0, 0], isotropic devices, the kron gain matrix): every x row
   and every 1-DOF signal is the 1-DOF run's bit for bit, under every preset and both
   `tdpc.energy`, on the ideal and on a delayed channel; the y and z rows are exactly 0.
   Nothing here is computed from the n-DOF code: the expected numbers are the 1-DOF kernel's.
3. The same scenario rotated (set-point direction and wall normal R e_x; the scalar position
   scale mu is R mu R^T already) under `total`: each vector row is R times the unrotated
   one and the scalar rows and run metrics are the same to 1e-9 relative. Not bit for bit:
   a rotated vector's components are rounded products, so every sum x + y + z rounds anew.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from telepass.config.presets import PRESETS
from telepass.sim.signals import SIGNALS
from telepass.sim.signals_nd import PER_AXIS_ENERGY, VECTOR, axis_name
from telepass.sim.simulate import simulate

DELAYED = {"channel.delay": 0.05}  # 50 ms each way


@functools.cache
def _one(preset: str, delayed: bool):
    return simulate("paper", tdpc=preset, overrides=dict(DELAYED) if delayed else None)


def _nd(preset: str, energy: str, dof: int = 3, delayed: bool = False, **extra):
    overrides = {"dof": dof, "tdpc.energy": energy, **(DELAYED if delayed else {}), **extra}
    return simulate("paper", tdpc=preset, overrides=overrides)


def _assert_x_is_the_1dof_run(nd, one, dof):
    """Under per-axis two-layer each axis has its tank, resting at H_d where it does not
    move: the summed tank rows (and the least tank level) are the 1-DOF run's plus those."""
    assert not nd.diverged and len(nd.t) == len(one.t)
    per_axis = nd.tdpc.energy == "per-axis"
    tanks = ("tank_m", "tank_s") if per_axis and nd.tdpc.two_layer else ()
    for name in SIGNALS:  # the normal components and the energies, as the 1-DOF run's
        if name not in tanks:
            assert np.array_equal(nd.series[name], one.series[name]), name
    for name in VECTOR:
        assert np.array_equal(nd.series[axis_name(name, 0)], one.series[name]), name
        for axis in range(1, dof):
            assert not nd.series[axis_name(name, axis)].any(), axis_name(name, axis)
    for name in PER_AXIS_ENERGY if per_axis else ():
        assert np.array_equal(nd.series[axis_name(name, 0)], one.series[name]), name
        for axis in range(1, dof):
            rest = nd.tdpc.tank_desired if name in tanks else 0.0
            assert np.all(nd.series[axis_name(name, axis)] == rest), axis_name(name, axis)
    for path, value in _leaves(one.metrics):  # every 1-DOF metric, as the 1-DOF run's
        if not (tanks and path == ("tank_level_min",)):
            assert _at(nd.metrics, path) == value or value != value, path


def _leaves(tree, path=()):
    """(path, value) of every number, string or boolean in a nested metrics dict / list."""
    items = tree.items() if isinstance(tree, dict) else enumerate(tree)
    for key, value in items:
        if isinstance(value, (dict, list)):
            yield from _leaves(value, (*path, key))
        else:
            yield (*path, key), value


def _at(tree, path):
    for key in path:
        tree = tree[key]
    return tree


@pytest.mark.parametrize("energy", ["total", "per-axis"])
@pytest.mark.parametrize("preset", list(PRESETS))
def test_3dof_along_x_is_the_1dof_run_bit_for_bit(preset, energy):
    _assert_x_is_the_1dof_run(_nd(preset, energy), _one(preset, False), 3)


@pytest.mark.parametrize("energy", ["total", "per-axis"])
@pytest.mark.parametrize("preset", ["extended", "delayed", "delayed-extended", "two-layer"])
def test_3dof_along_x_over_a_delayed_channel_is_the_1dof_run(preset, energy):
    _assert_x_is_the_1dof_run(_nd(preset, energy, delayed=True), _one(preset, True), 3)


@pytest.mark.parametrize("energy", ["total", "per-axis"])
def test_2dof_along_x_is_the_1dof_run_and_reports_no_z(energy):
    nd = _nd("delayed", energy, dof=2, delayed=True)
    _assert_x_is_the_1dof_run(nd, _one("delayed", True), 2)
    assert "q_m_z" not in nd.series and "q_m_y" in nd.series


def _rotation() -> np.ndarray:
    """A rotation that takes x off every axis: about z by 30 deg, then about x by 50 deg."""
    a, b = np.radians(30.0), np.radians(50.0)
    Rz = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0, 0, 1.0]])
    Rx = np.array([[1.0, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    return Rx @ Rz


# `delayed` does not hold it (measured at 1f729cc: vectors 8.9e-4, F_pas 1.0e-3 relative, the
# free-space felt_force_step_max 0.0228 vs 0.0252 N; verdicts equal): its per-port cuts branch
# on exact comparisons (`target == F`, the refusal's write-off), so a rounding of the rotated
# components flips a branch. Open (README "Multi-DOF"); strict, so a fix shows here.
ROTATION_OPEN = pytest.mark.xfail(strict=True, reason="per-port cuts branch on rounding")


@pytest.mark.parametrize("preset", ["standard", "extended",
                                    pytest.param("delayed", marks=ROTATION_OPEN),
                                    "two-layer"])
def test_rotated_scenario_rotates_vectors_and_keeps_scalars(preset):
    R = _rotation()
    u = R[:, 0].tolist()
    base = _nd(preset, "total")
    turned = _nd(preset, "total", **{"human.setpoint.direction": u,
                                     "environment.wall_normal": u})
    assert not turned.diverged and len(turned.t) == len(base.t)
    for name in VECTOR:  # R times the unrotated vector (whose y and z are 0)
        x = base.series[axis_name(name, 0)]
        size = max(np.abs(x).max(), 1e-300)
        for axis in range(3):
            np.testing.assert_allclose(turned.series[axis_name(name, axis)], R[axis, 0] * x,
                                       rtol=0, atol=1e-9 * size, err_msg=f"{name} {axis}")
    for name in SIGNALS:  # normal components, energies: the unrotated run's
        a, b = turned.series[name], base.series[name]
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * max(np.abs(b).max(), 1e-300),
                                   err_msg=name)
    run_level = {key: base.metrics[key] for key in _one(preset, False).metrics}  # not per axis
    for path, value in _leaves(run_level):  # verdicts equal, numbers to 1e-9 relative
        if isinstance(value, float):
            assert _at(turned.metrics, path) == pytest.approx(value, rel=1e-9, abs=1e-12,
                                                              nan_ok=True), path
        else:
            assert _at(turned.metrics, path) == value, path

"""Brent's root finder and bounded minimiser (telepass.analysis.scalar) against scipy's."""

import math

import pytest
import scipy.optimize

from telepass.analysis.scalar import brentq, minimize_bounded

ROOTS = [
    (lambda x: x**3 - 2 * x - 5, 2.0, 3.0),
    (lambda x: math.cos(x) - x, 0.0, 1.0),
    (lambda x: math.exp(x) - 1e6, 0.0, 20.0),
    (lambda x: 1.0 if x < 0.3 else -1.0, 0.0, 1.0),  # a step: bisection only
    (lambda x: 0.375 - 3.4 * (4000 + 10**x) ** 2 / (91 * 4000 * 10**x), 2.0, 2.8),
]


@pytest.mark.parametrize("f, a, b", ROOTS)
def test_brentq_finds_scipys_root(f, a, b):
    ours = brentq(f, a, b, xtol=1e-12, rtol=1e-15)
    assert ours == pytest.approx(scipy.optimize.brentq(f, a, b, xtol=1e-12, rtol=1e-15),
                                 abs=1e-11)
    assert a <= ours <= b


def test_brentq_refuses_a_bracket_without_a_sign_change():
    with pytest.raises(ValueError):
        brentq(lambda x: x * x + 1, -1.0, 1.0)


MINIMA = [
    (lambda x: (x - 0.7) ** 2, 0.0, 2.0),
    (lambda x: abs(x - 0.25), 0.0, 1.0),  # a kink
    (lambda x: math.sin(x), 3.0, 6.0),
    (lambda x: -1.0 / (1e-6 + (x - 1.3) ** 2), 1.0, 1.6),  # a narrow dip
    (lambda x: x, 0.0, 1.0),  # at the edge
]


@pytest.mark.parametrize("f, a, b", MINIMA)
def test_minimize_bounded_matches_scipy(f, a, b):
    x, fx = minimize_bounded(f, a, b, xatol=1e-10)
    ref = scipy.optimize.minimize_scalar(f, bounds=(a, b), method="bounded",
                                         options={"xatol": 1e-10})
    assert x == pytest.approx(ref.x, abs=1e-7)
    assert fx == f(x) and fx == pytest.approx(ref.fun, rel=1e-9, abs=1e-9)

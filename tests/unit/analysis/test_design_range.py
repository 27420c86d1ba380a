"""`design` over the whole accepted range: BEP verdicts monotone in K_e_max from 1e-3 to 1e12
N/m (and at the ends of the float range), extreme controllers answered correctly or refused
in one line, free space answered for free space."""

import math

import numpy as np
import pytest
from typer.testing import CliRunner

import telepass
from telepass.analysis.bounds import bep_bound
from telepass.analysis.criteria import bep
from telepass.analysis.design import bep_limit
from telepass.analysis.search import chain_with_mu_lambda
from telepass.cli.main import app

PHANTOM = ["master.mass=0.1", "master.damping=0.5", "slave.mass=2.0", "slave.damping=20.0",
           "controller.force_scale=0.06"]
DEVICES = {"paper": [], "phantom": PHANTOM}
KES = np.geomspace(1e-3, 1e12, 31)


def closed_form(sc, ke):
    c = sc.controller
    return bep_bound(sc.slave.mass, sc.master.damping, sc.slave.damping, c.kp, c.kv, ke)


@pytest.mark.parametrize("device", DEVICES)
def test_bep_verdict_never_comes_back_as_ke_max_grows(device):
    sc = telepass.load_scenario("paper", DEVICES[device])
    switched = 0
    # the scenario's own mu*lam, and ones whose verdict switches at low and high K_e_max
    for mu_lambda in (sc.controller.position_scale * sc.controller.force_scale,
                      closed_form(sc, 1.0), closed_form(sc, 1e9)):
        chain = chain_with_mu_lambda(sc, mu_lambda)
        verdicts = [bep(chain, ke).holds for ke in KES]
        first_fail = verdicts.index(False) if False in verdicts else len(verdicts)
        assert verdicts == [True] * first_fail + [False] * (len(verdicts) - first_fail)
        switched += 0 < first_fail < len(verdicts)
        for ke, holds in zip(KES, verdicts, strict=True):  # and each one is eq. (6)'s
            bound = closed_form(sc, ke)
            if abs(mu_lambda - bound) > 1e-6 * bound:
                assert holds == (mu_lambda < bound), (mu_lambda, ke)
    assert switched >= 2  # not vacuous: the verdict does change inside the range


@pytest.mark.parametrize("device", DEVICES)
def test_largest_mu_lambda_shrinks_as_ke_max_grows(device):
    sc = telepass.load_scenario("paper", DEVICES[device])
    limits = [bep_limit(sc, ke) for ke in np.geomspace(1e-3, 1e12, 11)]
    limits = [math.inf if x is None else x for x in limits]
    assert limits == sorted(limits, reverse=True)
    assert limits[-1] == pytest.approx(closed_form(sc, 1e12), rel=1e-6)


@pytest.mark.parametrize("override, key", [
    ("controller.kp=1e308", "controller.kp"),
    ("controller.kv=1e308", "controller.kv"),
    ("master.damping=1e308", "master.damping"),
    ("slave.damping=1e308", "slave.damping"),
    ("controller.force_scale=1e308", "controller.force_scale"),
    ("controller.kp=1e40", "controller.kp"),  # damping ratio 6e-19: unresolvable
    ("controller.kv=0", "controller.kv"),
])
def test_design_refuses_values_it_cannot_compute_with_in_one_line(override, key):
    extra = ["--set", "slave.damping=0"] if override == "controller.kv=0" else []
    result = CliRunner().invoke(app, ["design", "--json", "--set", override, *extra])
    assert result.exit_code == 2, result.output
    assert result.stdout == ""
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert result.stderr.startswith(f"telepass: error: scenario 'paper': {key}: ")


def test_design_without_a_wall_names_the_real_cause(tmp_path):
    # free-space has no wall (0 N/m): one line naming the segments, not an unasked --ke-max
    result = CliRunner().invoke(app, ["design", "free-space", "--json"])
    assert result.exit_code == 2
    assert "environment.segments: no wall to design for" in result.stderr
    assert "\n" not in result.stderr.strip()

"""`design` over the whole accepted range: BEP verdicts monotone in K_e_max from 1e-3 to 1e12
N/m (and at the ends of the float range), extreme controllers answered correctly or refused
in one line, free space answered for free space."""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

import telepass
from telepass.analysis.bep import bep
from telepass.analysis.bounds import absolute_stability_bound, bep_bound
from telepass.analysis.design import (
    absolute_stability_limit,
    bep_limit,
    chain_with_mu_lambda,
    design_report,
)
from telepass.cli import app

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


def test_the_ends_of_the_float_range():
    paper = telepass.load_scenario("paper")
    c, m, s = paper.controller, paper.master, paper.slave
    for ke in (0.0, 1e-300):  # free space, and a wall as good as none
        r = design_report(paper, ke)["bounded_environment"]
        assert r["passive"] and r["mu_lambda_max"] is None  # every mu*lam up to 1e12
    rigid = m.damping * (s.damping + c.kv) / (s.mass * c.kp)  # eq. (6) as K_e_max -> inf
    for ke in (1e100, 1e300, 1.7e308):
        r = design_report(paper, ke)["bounded_environment"]
        assert r["passive"] is False
        assert r["mu_lambda_max"] == pytest.approx(rigid, rel=1e-6)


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


def test_a_stiff_but_computable_controller_gets_the_closed_form_answers():
    sc = telepass.load_scenario("paper", {"controller.kp": 1e20})
    c, m, s = sc.controller, sc.master, sc.slave
    assert bep_limit(sc, 2000.0) == pytest.approx(closed_form(sc, 2000.0), rel=1e-6)
    assert absolute_stability_limit(sc) == pytest.approx(
        absolute_stability_bound(s.mass, m.damping, s.damping, c.kp, c.kv), rel=1e-6)


@pytest.mark.parametrize("args", [["design", "free-space"], ["design", "--ke-max", "0"]])
def test_design_without_a_wall_answers_for_free_space(args, tmp_path):
    result = CliRunner().invoke(app, [*args, "--json", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    for kind in ("bound", "re-zin", "eta"):  # the figures too, without a wall
        assert (tmp_path / f"design-{kind}.png").read_bytes()[:4] == b"\x89PNG"
    be = json.loads(result.stdout)["bounded_environment"]
    assert be["ke_max"] == 0.0
    assert be["passive"] is True and be["mu_lambda_max"] is None
    assert be["guaranteed_ke_max"] == pytest.approx(505.67, rel=1e-4)  # the paper's chain
    text = CliRunner().invoke(app, args).stdout
    assert "BEP, free space (no wall):" in text and "> 1e+12" in text

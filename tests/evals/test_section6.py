"""Section VI of the paper, run whole: the outcomes of Figs. 3-7 on the built-in scenarios.

Thresholds come from the paper's wording: "bounces" = at least 3 contact episodes in a
segment; "highly active" in free space = damper RMS force of at least 0.5 N; "minimal" = at
most 10% of the standard TDPC's free-space RMS.
"""

import numpy as np
import pytest

import telepass
from telepass.studies.reproduce import reproduce


@pytest.fixture(scope="module")
def runs():
    sc = telepass.load_scenario("paper")
    return {p: telepass.simulate(sc, p) for p in ("none", "standard", "extended-full",
                                                  "extended", "extended-conservative")}


def segs(run):
    return run.metrics["segments"]


def test_fig4_no_tdpc_stable_soft_contact_bouncing_hard_contact(runs):
    s = segs(runs["none"])
    assert s[0]["contact_episodes"] == 1
    assert s[1]["contact_episodes"] >= 3


def test_fig5_standard_tdpc_stops_the_bounce_but_acts_in_free_space(runs):
    s = segs(runs["standard"])
    assert [x["contact_episodes"] for x in s] == [1, 1]
    assert s[0]["free"]["damper_force_rms"] >= 0.5


def test_fig6_full_compensation_builds_up_and_never_acts(runs):
    r = runs["extended-full"]
    assert r.metrics["energy_balance_min"] >= 0.0
    assert r.metrics["damper_energy"] == 0.0
    assert np.all(r.F_pas == 0.0)
    assert segs(r)[1]["contact_episodes"] >= 3


def test_fig7_extended_tdpc_stable_and_quiet(runs):
    ext, std = segs(runs["extended"]), segs(runs["standard"])
    assert [x["contact_episodes"] for x in ext] == [1, 1]
    assert ext[0]["free"]["damper_force_rms"] <= 0.1 * std[0]["free"]["damper_force_rms"]
    assert ext[0]["contact"]["damper_energy"] < std[0]["contact"]["damper_energy"]


def test_strategy_2_is_stable_and_more_active_than_strategy_1(runs):
    # Section V-B: strategy 2 (both when-negative) never builds up but acts more often
    cons, ext = runs["extended-conservative"], runs["extended"]
    assert [x["contact_episodes"] for x in segs(cons)] == [1, 1]
    assert cons.metrics["damper_energy"] > ext.metrics["damper_energy"]


def test_fig3_three_balances_in_free_space():
    sc = telepass.load_scenario("free-space")
    std, full, part = (telepass.simulate(sc, p) for p in ("standard", "extended-full",
                                                           "extended"))
    # one and the same motion: the damper is off (alpha = 0)
    assert np.array_equal(std.q_s, full.q_s) and np.array_equal(std.q_s, part.q_s)
    assert std.H[-1] < 0  # eq. (8) goes negative
    assert full.H[-1] > full.H[len(full.H) // 2] > 0  # eq. (9) builds up
    assert np.abs(part.H).max() < 0.1 * full.H[-1]  # partial compensation stays near zero


def test_reproduce_writes_figures_and_a_summary(tmp_path):
    claims = reproduce(tmp_path)
    assert all(c.holds for c in claims), [c for c in claims if not c.holds]
    names = {p.name for p in tmp_path.iterdir()}
    assert {"summary.md", "metrics.json", "figure-fig3.png", "figure-fig4-none.png",
            "figure-fig7-extended.png", "figure-compare.png"} <= names
    summary = (tmp_path / "summary.md").read_text()
    assert f"{len(claims)} of {len(claims)} statements hold" in summary
    # the transparency cost: standard's damper is most of what the operator feels in free
    # space (64 %, README), extended's a few per cent
    table = summary.split("## Transparency cost of each preset")[1]
    rows = {line.split(" | ")[1]: line.split(" | ") for line in table.splitlines()
            if line.startswith("| fig") and not line.startswith("| figure")}
    share = {preset: float(row[3].split(" / ")[0].rstrip("%")) for preset, row in rows.items()}
    assert share["standard"] > 50 and share["extended"] < 10 and share["none"] == 0
    # Section VII's third cause, in numbers: the paper's light grasp (b_h = 4 Ns/m) is below
    # the operator damping the slave port needs (5.3 Ns/m, tests/unit/analysis)
    operator = summary.split("## Bounded Operator (Section VII)")[1]
    assert "not passive" in operator and "5.34 Ns/m" in operator and "Fig. 6" in operator

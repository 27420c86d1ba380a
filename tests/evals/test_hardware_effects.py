"""Sensor and actuator non-idealities on the paper scenario: the energy observers drift.

Reference: the ideal runs of the same presets (the Section VI reproduction)."""

import pytest

from telepass.studies.hardware_effects import hardware_markdown, hardware_runs


@pytest.fixture(scope="module")
def runs():
    return hardware_runs()


def _free_rms(run):
    return run.metrics["segments"][0]["free"]["damper_force_rms"]


def test_encoder_quantisation_makes_the_extended_damper_act_in_free_space(runs):
    ideal, coarse = runs["ideal"], runs["encoder 0.1 mm"]
    assert _free_rms(coarse["extended"]) > 5 * _free_rms(ideal["extended"])
    assert coarse["standard"].metrics["damper_energy"] > ideal["standard"].metrics["damper_energy"]
    fine = runs["encoder 20 um"]["extended"]  # a finer encoder drifts less
    assert _free_rms(ideal["extended"]) < _free_rms(fine) < _free_rms(coarse["extended"])


def test_a_force_bias_builds_up_the_extended_balance(runs):
    ideal = runs["ideal"]["extended"].metrics["energy_balance_max"]
    assert runs["force bias 0.2 N"]["extended"].metrics["energy_balance_max"] > 1.5 * ideal


def test_full_compensation_hides_every_drift_behind_its_build_up(runs):
    # Fig. 6: with eq. (9) the balance only grows, so its damper never acts, whatever the sensor.
    for by_preset in runs.values():
        assert by_preset["extended-full"].metrics["damper_energy"] == 0.0


def test_no_condition_diverges_and_the_summary_reports_them_all(runs):
    assert not any(r.diverged for by_preset in runs.values() for r in by_preset.values())
    text = "\n".join(hardware_markdown(runs))
    assert all(f"| {name} |" in text for name in runs)

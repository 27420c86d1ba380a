"""Transparency of the design: the impedance the operator feels against the environment's.

With the slave on a wall Z_e = K_e / s + B_e, the operator feels the transmitted impedance
Z_t = Z_in(jw) (`twoport.input_impedance`); ideally (eq. 13) Z_t = lam mu Z_e. The Z-width is
the mean distance in decades between |Z_in| on that wall and in free space (`twoport.z_width`).
Both are evaluated over one band for every model, 0.1 Hz to the scenario's Nyquist
frequency, so the continuous and the sampled numbers compare.
"""

from __future__ import annotations

import numpy as np

from telepass.analysis.twoport import Chain, environment_impedance, hybrid, input_impedance, z_width
from telepass.config.schema import Scenario

BAND_LOW_HZ = 0.1
N_BAND = 400
BANDWIDTH_DB = 3.0  # |Z_t / Z_e| within this of its 0.1 Hz value: the transparency bandwidth


def band(scenario: Scenario, n: int = N_BAND) -> np.ndarray:
    """Angular frequencies, log-spaced from 0.1 Hz to Nyquist (pi * sample_rate)."""
    return np.geomspace(2 * np.pi * BAND_LOW_HZ, np.pi * scenario.sample_rate, n)


def impedance_ratio(chain: Chain, omega: np.ndarray, K_e: float, B_e: float = 0.0):
    """Z_t / Z_e over `omega` (complex): lam mu for a perfectly transparent chain."""
    Z_e = environment_impedance(omega, K_e, B_e)
    return input_impedance(hybrid(chain, omega), Z_e) / Z_e


def transparency_report(scenario: Scenario, K_e: float, model: str = "continuous") -> dict:
    """The `transparency` entry of `design --json` for a wall of stiffness K_e: the Z-width
    (decades), |Z_t / Z_e| at 0.1 Hz against the ideal lam mu, and the frequency (Hz) where
    |Z_t / Z_e| first leaves its 0.1 Hz value by 3 dB (None: never in the band)."""
    chain = Chain.from_scenario(scenario, model)
    w = band(scenario)
    c = scenario.controller
    ideal = c.position_scale * c.force_scale
    mag = np.abs(impedance_ratio(chain, w, K_e))
    off = np.flatnonzero(np.abs(20.0 * np.log10(mag / mag[0])) > BANDWIDTH_DB)
    return {"stiffness": K_e, "band_hz": [BAND_LOW_HZ, scenario.sample_rate / 2],
            "z_width": z_width(chain, w, K_e), "ideal_ratio": ideal,
            "ratio_low": float(mag[0]),
            "bandwidth_hz": float(w[off[0]] / (2 * np.pi)) if off.size else None}

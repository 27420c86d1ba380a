"""A delay in seconds as whole samples: the one rounding rule of the kernel, the channel's
tables and the frequency-domain model (numpy only, so the analysis loads no compiled code).

Nearest sample, halves up: `floor(t * sample_rate + 0.5 + 1e-9)`. The 1e-9 sample keeps decimal
inputs such as 1.005 s at 1 kHz at 1005 samples, not 1004 (1.005 * 1000 is 1004.9999999999999).
"""

from __future__ import annotations

import numpy as np

_ROUNDING_SLACK = 1e-9  # samples
# Samples are clipped to this before the cast, so that an unbounded jitter draw (normal, pareto)
# neither overflows int64 nor wraps when added to a sample index: a packet delayed that long
# arrives after any run (at most 1e8 samples), so it is not delivered.
MAX_STEPS = 2.0**62


def to_samples(seconds: np.ndarray | float, sample_rate: float) -> np.ndarray:
    """Whole samples, nearest with halves up; within +-MAX_STEPS."""
    with np.errstate(over="ignore"):  # an inf product is clipped as any other
        steps = np.floor(np.asarray(seconds) * sample_rate + 0.5 + _ROUNDING_SLACK)
    return np.clip(steps, -MAX_STEPS, MAX_STEPS).astype(np.int64)

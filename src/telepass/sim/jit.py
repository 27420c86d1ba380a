"""The numba options every compiled function of telepass is built with: `@njit(**JIT)`.

- `cache`: compiled code is kept on disk (`__pycache__`), so a new process loads it.
- `error_model="numpy"`: a float division by zero gives inf or nan, as IEEE 754 and numpy do,
  instead of raising ZeroDivisionError. numba's default ("python") puts a test and an
  exception path around every division, which keeps the RK4 stages from being optimised as
  straight-line arithmetic: with it the paper run takes 2.5x as long. The result of every
  division by a non-zero number is the same under both models, so results do not change;
  every divisor in the compiled code is non-zero by validation or guarded where it may be
  zero.

Never add `fastmath`: it lets LLVM reassociate floating-point sums, and results must stay the
same bit for bit as the reference kernel's (tests/reference_kernel.py).
"""

from __future__ import annotations

JIT = {"cache": True, "error_model": "numpy"}

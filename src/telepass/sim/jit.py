"""The numba options every compiled function of telepass is built with: `@njit(**JIT)`, plus
`nogil=True` where a batch of runs calls it from threads and `inline="always"` where a small
callee is inlined into its caller (both leave results unchanged).

- `cache`: compiled code is kept on disk, in a directory keyed on the sources it is built
  from (`telepass.sim.cachekey`), so a new process loads it and an edit anywhere in them is
  compiled. Where no cache directory can be written, the code is compiled in every process
  instead, and one line on stderr says so.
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

import sys

from telepass.sim.cachekey import use, writable

CACHE_DIR = use()  # before any function is decorated: every compiled module imports JIT
CACHED = writable(CACHE_DIR)
if not CACHED:
    # numba would fall back to the unkeyed __pycache__ (stale code) or raise: compile instead
    print(f"telepass: compiling without a cache: {CACHE_DIR} is not writable; every run "
          "compiles again", file=sys.stderr)

JIT = {"cache": CACHED, "error_model": "numpy"}

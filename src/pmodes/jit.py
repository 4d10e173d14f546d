"""The single place that sets numba's compilation policy for every pMODES kernel.

Kernels are decorated with :func:`njit` (serial) or :func:`njit_parallel` (``prange`` over operating
points). The plain-Python function stays reachable as ``kernel.py_func`` for reference tests.
``cache=False`` on purpose: on-disk caching is unsafe with several processes writing at once
(numba issue #10128) and the campaign runs many; compile once per worker instead.
"""

from __future__ import annotations

import numba

JIT_FLAGS = {"cache": False, "fastmath": False, "error_model": "numpy"}


def njit(function):
    """Compile ``function`` with the project's serial JIT flags."""
    return numba.njit(**JIT_FLAGS)(function)


def njit_parallel(function):
    """Compile ``function`` with the project's flags and ``parallel=True`` (for ``numba.prange``)."""
    return numba.njit(parallel=True, **JIT_FLAGS)(function)

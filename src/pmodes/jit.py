"""The single place that sets numba's compilation policy for every pMODES kernel.

Kernels are decorated with :func:`njit` (serial) or :func:`njit_parallel` (``prange`` over operating
points); :func:`njit_inline` marks a stage that numba inlines into its caller at compile time (numba IR): the
engine's per-step stages, whose calls would otherwise cost argument passing and reference counting at every
crank-angle step, and its once-per-point stages, which compile faster inside their caller than as separate
functions. The plain-Python function stays reachable as ``kernel.py_func`` for reference tests.

On-disk caching. Compiling the engine kernels takes tens of seconds, so compiled code is cached
(``cache=True``) in a directory keyed by :func:`pmodes.provenance.physics_digest` (the sources that determine
the numbers, docstrings and comments ignored): numba's own cache key only looks at the decorated function's
file, so editing a kernel it calls would otherwise reuse stale machine code (numba issue #6845). Numba writes a cache entry to a temporary file and renames it, which is atomic on a
local file system; ``tests/test_jit_cache.py`` compiles from several processes at once into one empty cache
and checks the results (numba #10128). ``PMODES_NUMBA_CACHE=0`` turns caching off; a
``NUMBA_CACHE_DIR`` set by the user is respected as is.
"""

from __future__ import annotations

import os
from pathlib import Path

import numba

from pmodes.provenance import physics_digest

CACHE_ENABLED = os.environ.get("PMODES_NUMBA_CACHE", "1") != "0"
JIT_FLAGS = {"cache": CACHE_ENABLED, "fastmath": False, "error_model": "numpy"}


def _cache_directory() -> str | None:
    if not CACHE_ENABLED or os.environ.get("NUMBA_CACHE_DIR"):
        return None
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "pmodes" / "numba"
    return str(base / f"{numba.__version__}-{physics_digest()}")


CACHE_DIR = _cache_directory()
if CACHE_DIR is not None:
    # must be set before the first decorator runs: numba picks the cache locator at decoration time
    numba.config.CACHE_DIR = CACHE_DIR


def njit(function):
    """Compile ``function`` with the project's serial JIT flags."""
    return numba.njit(**JIT_FLAGS)(function)


def njit_inline(function):
    """Compile ``function`` with the project's serial JIT flags, inlined into every caller (``inline="always"``)."""
    return numba.njit(inline="always", **JIT_FLAGS)(function)


def njit_parallel(function):
    """Compile ``function`` with the project's flags and ``parallel=True`` (for ``numba.prange``)."""
    return numba.njit(parallel=True, **JIT_FLAGS)(function)

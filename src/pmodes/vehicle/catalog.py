"""Every drive cycle by name: the bundled standard cycles (:mod:`pmodes.vehicle.cycles`) and the named
commutes assembled from them (:mod:`pmodes.vehicle.commutes`).

It sits above both modules so that neither imports the other's user (commutes are built from standard
cycles; the standard-cycle module knows nothing of commutes).
"""

from __future__ import annotations

import functools

from pmodes.vehicle.commutes import COMMUTE_NAMES, load_commute
from pmodes.vehicle.cycles import STANDARD_CYCLE_NAMES, DriveCycle, load_standard_cycle

__all__ = ["available_cycles", "load_cycle"]

# commutes are immutable: build each once per process, as the standard cycles are read once
_cached_commute = functools.lru_cache(maxsize=None)(load_commute)


def available_cycles(include_commutes: bool = True) -> list[str]:
    """Names accepted by :func:`load_cycle`.

    Parameters
    ----------
    include_commutes : bool
        Also list the 16 named commutes of :mod:`pmodes.vehicle.commutes` (after the standard cycles).

    Returns
    -------
    list of str
        The 21 standard cycle names (sorted), then the commute names in their stable order.
    """
    return list(STANDARD_CYCLE_NAMES) + (list(COMMUTE_NAMES) if include_commutes else [])


def load_cycle(name: str) -> DriveCycle:
    """Load a bundled standard cycle or a named commute.

    Parameters
    ----------
    name : str
        A standard cycle name (``"udds"``, ``"hwfet"``, ... see :data:`STANDARD_CYCLE_NAMES`, case-insensitive,
        ``.csv`` suffix allowed) or a commute name (:data:`pmodes.vehicle.commutes.COMMUTE_NAMES`).

    Returns
    -------
    DriveCycle
        The cycle (arrays are read-only and cached; the cycle is immutable).

    Raises
    ------
    KeyError
        If ``name`` is neither a bundled cycle nor a commute.
    """
    key = str(name).lower().removesuffix(".csv")
    if key in STANDARD_CYCLE_NAMES:
        return load_standard_cycle(key)
    if key not in COMMUTE_NAMES:
        raise KeyError(f"unknown drive cycle {name!r}; available: {', '.join(available_cycles())}")
    return _cached_commute(key)

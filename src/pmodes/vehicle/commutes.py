"""Sixteen named, reproducible 1,500-s commutes assembled from the bundled standard cycles.

The paper (§3.2) simulates 16 drive cycles of 1,500 s each (a 25-minute commute at 1 Hz). The real
commutes are not published, so pMODES builds 16 from pieces of the standard cycles, by the recipe in
``pmodes/data/commutes.toml`` (the config; edit it there, not here). No randomness is involved: the same
recipe gives the same trace, sample for sample.

Assembly rules (applied in this order)
--------------------------------------
1. **Segments.** A segment is ``{cycle, start_s, end_s}`` (a slice of a standard cycle; the bounds default
   to the whole cycle) or ``{idle_s}`` (that many seconds at standstill, e.g. a traffic light).
2. **Snap to standstill.** ``start_s`` moves back to the nearest sample at or before it with zero speed,
   ``end_s`` forward to the nearest one at or after it. Every bundled cycle starts and ends at rest, so
   such samples always exist. A segment therefore begins and ends at v = 0.
3. **Join.** Consecutive segments are joined at their standstill end points: the first sample of a segment
   (v = 0) coincides with the last sample of the previous one (v = 0) and is dropped, so the speed is
   continuous and the time axis stays 0, 1, 2, ... .
4. **Trim.** If the joined trace runs past ``length_s`` (1,500 s), it is cut at the last standstill sample at
   or before ``length_s``, so a commute never ends in motion.
5. **Pad.** Idle (v = 0) is appended to reach exactly ``length_s``. The recipe is rejected if the padding
   needed exceeds ``max_pad_s`` (so a recipe cannot silently become mostly idle).

A commute has ``length_s + 1`` samples (t = 0 ... 1,500 s) and hence 1,500 one-second intervals, the 1,500
operating points per drive cycle of the paper. Each commute carries a ``mix`` label (``urban``,
``suburban``, ``highway``); the mixes differ in mean speed (tested).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources

import numpy as np

from pmodes.vehicle.cycles import STANDARD_CYCLE_NAMES, DriveCycle, load_standard_cycle

__all__ = ["COMMUTE_NAMES", "Commute", "commute_recipe", "load_commute", "assemble_commute"]


def _read_recipe():
    text = resources.files("pmodes").joinpath("data", "commutes.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


_RECIPE = _read_recipe()

#: The 16 commute names in their stable (recipe file) order.
COMMUTE_NAMES: tuple[str, ...] = tuple(c["name"] for c in _RECIPE["commute"])


@dataclass(frozen=True, eq=False)
class Commute(DriveCycle):
    """A :class:`DriveCycle` assembled by the commute recipe, with its mix label and resolved segments.

    Parameters
    ----------
    mix : str
        ``"urban"``, ``"suburban"`` or ``"highway"``.
    segments : tuple
        Resolved segments after snapping: ``(cycle, start_s, end_s)`` or ``("idle", 0, idle_s)``; the
        padding appears as a last idle segment.
    """

    mix: str = ""
    segments: tuple = ()


def commute_recipe(name: str) -> dict:
    """Return the recipe entry (a dict from ``commutes.toml``) of commute ``name``."""
    for entry in _RECIPE["commute"]:
        if entry["name"] == name:
            return entry
    raise KeyError(f"unknown commute {name!r}; available: {', '.join(COMMUTE_NAMES)}")


def _snap_back(speed, k):
    while speed[k] != 0.0:
        k -= 1
    return k


def _snap_forward(speed, k):
    while speed[k] != 0.0:
        k += 1
    return k


def assemble_commute(name: str, segments, mix: str = "", length_s: int | None = None,
                     max_pad_s: int | None = None) -> Commute:
    """Assemble a commute from segments by the rules of the module docstring.

    Parameters
    ----------
    name : str
        Name of the result.
    segments : list of dict
        ``{"cycle": str, "start_s": int, "end_s": int}`` (bounds optional) or ``{"idle_s": int}``.
    mix : str
        Mix label stored on the result.
    length_s : int, optional
        Commute duration [s]; default from the recipe file (1,500).
    max_pad_s : int, optional
        Largest idle padding allowed [s]; default from the recipe file.

    Returns
    -------
    Commute

    Raises
    ------
    ValueError
        For an unknown cycle, bounds outside the cycle, or padding above ``max_pad_s``.
    """
    length_s = int(_RECIPE["length_s"] if length_s is None else length_s)
    max_pad_s = int(_RECIPE["max_pad_s"] if max_pad_s is None else max_pad_s)
    pieces = [np.zeros(1)]  # t = 0 at rest; each piece below starts one second after the previous end
    resolved = []
    for seg in segments:
        if "idle_s" in seg:
            idle_s = int(seg["idle_s"])
            if idle_s < 0:
                raise ValueError(f"commute {name!r}: idle_s must be >= 0, got {idle_s}")
            pieces.append(np.zeros(idle_s))
            resolved.append(("idle", 0, idle_s))
            continue
        cycle_name = seg["cycle"]
        if cycle_name not in STANDARD_CYCLE_NAMES:
            raise ValueError(f"commute {name!r}: segment cycle {cycle_name!r} is not a standard cycle")
        cycle = load_standard_cycle(cycle_name)
        speed = cycle.speed_mps
        last = speed.size - 1
        start = int(seg.get("start_s", 0))
        end = int(seg.get("end_s", last))
        if not 0 <= start < end <= last:
            raise ValueError(f"commute {name!r}: segment {cycle_name} [{start}, {end}] outside [0, {last}]")
        start, end = _snap_back(speed, start), _snap_forward(speed, end)
        pieces.append(speed[start + 1:end + 1])  # its first sample (v = 0) coincides with the join point
        resolved.append((cycle_name, start, end))
    speed_mps = np.concatenate(pieces)
    if speed_mps.size > length_s + 1:
        cut = _snap_back(speed_mps, length_s)
        speed_mps = speed_mps[:cut + 1]
        resolved.append(("trimmed_at", cut, length_s))
    pad = length_s + 1 - speed_mps.size
    if pad > max_pad_s:
        raise ValueError(f"commute {name!r}: recipe needs {pad} s of idle padding, more than max_pad_s = {max_pad_s}")
    if pad:
        speed_mps = np.concatenate([speed_mps, np.zeros(pad)])
        resolved.append(("idle", 0, pad))
    time_s = np.arange(length_s + 1, dtype=np.float64)
    return Commute(name, time_s, speed_mps, source="recipe:pmodes/data/commutes.toml", mix=mix,
                   segments=tuple(resolved))


def load_commute(name: str) -> Commute:
    """Build the named commute from the bundled recipe.

    Parameters
    ----------
    name : str
        One of :data:`COMMUTE_NAMES`.

    Returns
    -------
    Commute
        1,500 s at 1 Hz (1,501 samples), starting and ending at rest.
    """
    entry = commute_recipe(name)
    return assemble_commute(entry["name"], entry["segments"], mix=entry["mix"])

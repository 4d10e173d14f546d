"""The nominal conditions the ECU is calibrated at, and what "open loop" means for the drive model.

The ECU maps (:mod:`pmodes.drive.maps`) are calibrated by running the engine core on a grid at the
*nominal* conditions :data:`NOMINAL` (:func:`pmodes.drive.calibration.calibrate`). In a drive cycle the
swept parameters (spark or injection offset, gear-ratio scale, ambient temperature, humidity, internal
EGR, compression ratio) then move the engine off this calibration, as in open-loop operation: the ECU
keeps its nominal tables and its nominal air estimate (:mod:`pmodes.drive.air`). The same values are the
defaults of :class:`pmodes.drive.DriveSettings`.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Nominal", "NOMINAL"]


@dataclass(frozen=True)
class Nominal:
    """Nominal conditions of the calibration (also the defaults of ``pmodes.drive.DriveSettings``)."""

    ambient_temperature_k: float = 298.15
    relative_humidity: float = 0.5
    ambient_pressure_pa: float = 101325.0
    internal_egr_fraction: float = 0.05
    residual_temperature_k: float = 1000.0


NOMINAL = Nominal()

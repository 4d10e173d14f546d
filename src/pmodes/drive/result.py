"""The result of one drive-cycle run (:class:`DriveResult`): per-second series, totals and what made them."""

from __future__ import annotations

from dataclasses import dataclass

from pmodes.drive.maps import EcuMaps
from pmodes.drive.settings import DriveSettings
from pmodes.vehicle import Vehicle

__all__ = ["DriveResult"]


@dataclass(frozen=True, eq=False)
class DriveResult:
    """Result of one run: per-second ``series`` (name -> array) and ``totals`` (name -> float).

    ``series`` holds the columns of :mod:`pmodes.drive.columns`, ``totals`` those of
    :func:`pmodes.drive.fuel_economy.drive_totals`; ``maps`` are the ECU maps the run used, ``driveline`` the
    driveline trace of a vehicle run (None for a dyno trace) and ``cycle`` the trace that was driven.
    """

    series: dict
    totals: dict
    settings: DriveSettings
    vehicle: Vehicle
    cycle_name: str
    maps: EcuMaps
    driveline: object = None
    cycle: object = None

    def __len__(self):
        return int(self.series["time_s"].size)

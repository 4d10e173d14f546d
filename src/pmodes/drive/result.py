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

    def metadata(self) -> dict:
        """What made the numbers besides the trace and vehicle: the ECU's torque-control mode and the
        calibration tables (their sha256, shape and content; None without tables)."""
        tables = self.settings.calibration
        return {"torque_control": self.settings.torque_control,
                "calibration": None if tables is None else tables.metadata()}

    def __len__(self):
        return int(self.series["time_s"].size)

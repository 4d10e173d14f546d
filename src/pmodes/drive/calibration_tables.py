"""Calibration tables on top of the ECU's base maps: spark offset and extra EGR over engine speed x load.

An engine calibrator moves the ECU off its base calibration cell by cell: these tables hold, per (engine speed,
ECU load) cell, a spark offset [deg, + = advance] added to the base spark (and to the swept scalar
``DriveSettings.spark_offset_deg``) and an EGR mass fraction [-] added to the ECU's EGR map
(:func:`pmodes.drive.actuators.external_egr`). Between breakpoints the tables are interpolated bilinearly,
outside them clamped to the edge values (:func:`bilinear_clamped`), as production ECUs read their maps. The load
is the ECU's normalised load u (the inlet pressure on the map's axis, :mod:`pmodes.drive.maps`).

Bounds
    Spark offset in [-20, 20] deg (the range of ``DriveSettings.spark_offset_deg``); the commanded dilution
    (swept internal EGR + ECU map + table) in [0, :data:`MAX_TOTAL_EGR_FRACTION`] = [0, 0.4], and the external
    part (ECU map + table) >= 0, everywhere on the
    speed x load plane (:meth:`CalibrationTables.check_total_egr`; the ECU map does not depend on engine speed,
    and the table is linear in speed within a cell, so the check runs at the speed breakpoints over a fine
    load axis).

File format (JSON, ``python -m pmodes drive --calibration FILE.json``; example ``conf/calibration/example.json``)
    ``{"format": "pmodes-calibration-tables", "version": 1, "rpm_breakpoints": [...], "load_breakpoints": [...],
    "spark_offset_deg": [[...], ...], "egr_fraction": [[...], ...], "description": "..."}``: one row per rpm
    breakpoint, one column per load breakpoint; ``description`` is optional, other keys are refused.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["CalibrationTables", "bilinear_clamped", "bilinear_weights", "load_calibration_tables",
           "DEFAULT_RPM_BREAKPOINTS",
           "DEFAULT_LOAD_BREAKPOINTS", "FILE_FORMAT", "MAX_TOTAL_EGR_FRACTION", "SPARK_OFFSET_LIMITS_DEG"]

FILE_FORMAT = "pmodes-calibration-tables"
FILE_VERSION = 1
#: 8 speed breakpoints [rpm] spanning a gasoline car's drive cycles (idle ~700 rpm to the highway's ~3,000).
DEFAULT_RPM_BREAKPOINTS = (700.0, 1000.0, 1300.0, 1600.0, 2000.0, 2500.0, 3200.0, 4500.0)
#: 8 load breakpoints [-], denser at the part loads where the drive cycles spend their time.
DEFAULT_LOAD_BREAKPOINTS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.55, 0.75, 1.0)
SPARK_OFFSET_LIMITS_DEG = (-20.0, 20.0)
MAX_TOTAL_EGR_FRACTION = 0.4
_RPM_RANGE = (0.0, 10000.0)
_KEYS = ("format", "version", "rpm_breakpoints", "load_breakpoints", "spark_offset_deg", "egr_fraction")
#: Load points of the total-EGR check (the breakpoints are added): 1e-3 spacing.
_CHECK_LOADS = np.linspace(0.0, 1.0, 1001)


def bilinear_clamped(x_breakpoints, y_breakpoints, table, x, y):
    """Bilinear interpolation of ``table`` (shape (len(x_breakpoints), len(y_breakpoints))) at the points (x, y),
    each coordinate clamped to its breakpoint range.

    Written as v00 + f (v01 - v00) ... so that a uniform table returns its value exactly (no rounding).
    """
    xb = np.asarray(x_breakpoints, dtype=float)
    yb = np.asarray(y_breakpoints, dtype=float)
    t = np.asarray(table, dtype=float)
    xq = np.clip(np.asarray(x, dtype=float), xb[0], xb[-1])
    yq = np.clip(np.asarray(y, dtype=float), yb[0], yb[-1])
    i = np.clip(np.searchsorted(xb, xq, side="right") - 1, 0, xb.size - 2)
    j = np.clip(np.searchsorted(yb, yq, side="right") - 1, 0, yb.size - 2)
    w = (xq - xb[i]) / (xb[i + 1] - xb[i])
    f = (yq - yb[j]) / (yb[j + 1] - yb[j])
    low = t[i, j] + f * (t[i, j + 1] - t[i, j])
    high = t[i + 1, j] + f * (t[i + 1, j + 1] - t[i + 1, j])
    return low + w * (high - low)


def bilinear_weights(x_breakpoints, y_breakpoints, x, y):
    """The weights of :func:`bilinear_clamped` as a matrix: ``W @ table.ravel()`` (row-major, shape (len(x),
    len(x_breakpoints) * len(y_breakpoints))) is the interpolated table at the points (x, y), clamped alike.

    The lookup is linear in the table's values, so a calibration optimiser can write a cycle's per-second
    table values as one matrix product (and its gradient as the transpose).
    """
    xb = np.asarray(x_breakpoints, dtype=float)
    yb = np.asarray(y_breakpoints, dtype=float)
    xq = np.clip(np.asarray(x, dtype=float).ravel(), xb[0], xb[-1])
    yq = np.clip(np.asarray(y, dtype=float).ravel(), yb[0], yb[-1])
    i = np.clip(np.searchsorted(xb, xq, side="right") - 1, 0, xb.size - 2)
    j = np.clip(np.searchsorted(yb, yq, side="right") - 1, 0, yb.size - 2)
    w = (xq - xb[i]) / (xb[i + 1] - xb[i])
    f = (yq - yb[j]) / (yb[j + 1] - yb[j])
    weights = np.zeros((xq.size, xb.size * yb.size))
    rows = np.arange(xq.size)
    for di, dj, share in ((0, 0, (1 - w) * (1 - f)), (0, 1, (1 - w) * f), (1, 0, w * (1 - f)), (1, 1, w * f)):
        np.add.at(weights, (rows, (i + di) * yb.size + j + dj), share)
    return weights


def _refuse(field, value, allowed):
    return ValueError(f"CalibrationTables.{field} = {value!r} is not allowed: {allowed}")


def _breakpoints(field, values, low, high):
    try:
        b = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise _refuse(field, values, "expected a list of numbers") from None
    if b.ndim != 1 or b.size < 2:
        raise _refuse(field, values, "expected a list of at least 2 numbers")
    if not np.all(np.isfinite(b)):
        raise _refuse(field, values, "expected finite numbers")
    if np.any(np.diff(b) <= 0.0):
        k = int(np.flatnonzero(np.diff(b) <= 0.0)[0])
        raise _refuse(field, values, f"expected strictly increasing breakpoints ({b[k]:g} then {b[k + 1]:g})")
    if b[0] < low or b[-1] > high:
        raise _refuse(field, values, f"expected breakpoints within [{low:g}, {high:g}]")
    return tuple(float(v) for v in b)


def _table(field, values, shape, low, high, unit):
    try:
        t = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise _refuse(field, values, f"expected {shape[0]} rows of {shape[1]} numbers") from None
    if t.shape != shape:
        raise _refuse(field, values, f"expected shape {shape} (one row per rpm breakpoint, one column per load "
                                     f"breakpoint), got {t.shape}")
    bad = ~np.isfinite(t) | (t < low) | (t > high)
    if bad.any():
        i, j = (int(k) for k in np.argwhere(bad)[0])
        raise ValueError(f"CalibrationTables.{field}[{i}][{j}] = {float(t[i, j])!r} is not allowed: expected a finite "
                         f"number in [{low:g}, {high:g}] {unit}")
    return tuple(tuple(float(v) for v in row) for row in t)


@dataclass(frozen=True)
class CalibrationTables:
    """Spark-offset and extra-EGR tables over (engine speed, ECU load), validated (module docstring).

    Parameters
    ----------
    rpm_breakpoints : sequence of float
        Engine-speed breakpoints [rpm], strictly increasing, within (0, 10,000].
    load_breakpoints : sequence of float
        ECU load breakpoints [-], strictly increasing, within [0, 1].
    spark_offset_deg : 2-D sequence
        Spark offset [deg, + = advance] per (rpm, load) breakpoint, in [-20, 20].
    egr_fraction : 2-D sequence
        EGR mass fraction [-] added to the ECU's EGR map per (rpm, load) breakpoint, in [-0.4, 0.4]; the total
        with the swept internal EGR is checked by :meth:`check_total_egr` (``DriveSettings`` does it).

    The values are stored as tuples (hashable, like every DriveSettings field).
    """

    rpm_breakpoints: tuple
    load_breakpoints: tuple
    spark_offset_deg: tuple
    egr_fraction: tuple

    def __post_init__(self):
        rpm = _breakpoints("rpm_breakpoints", self.rpm_breakpoints, *_RPM_RANGE)
        load = _breakpoints("load_breakpoints", self.load_breakpoints, 0.0, 1.0)
        shape = (len(rpm), len(load))
        spark = _table("spark_offset_deg", self.spark_offset_deg, shape, *SPARK_OFFSET_LIMITS_DEG, "deg")
        egr = _table("egr_fraction", self.egr_fraction, shape, -MAX_TOTAL_EGR_FRACTION, MAX_TOTAL_EGR_FRACTION, "[-]")
        for name, value in (("rpm_breakpoints", rpm), ("load_breakpoints", load), ("spark_offset_deg", spark),
                            ("egr_fraction", egr)):
            object.__setattr__(self, name, value)

    @classmethod
    def uniform(cls, spark_offset_deg=0.0, egr_fraction=0.0, rpm_breakpoints=DEFAULT_RPM_BREAKPOINTS,
                load_breakpoints=DEFAULT_LOAD_BREAKPOINTS) -> CalibrationTables:
        """Tables holding one spark offset [deg] and one extra EGR fraction [-] in every cell (8 x 8 default)."""
        shape = (len(rpm_breakpoints), len(load_breakpoints))
        return cls(rpm_breakpoints, load_breakpoints, np.full(shape, float(spark_offset_deg)),
                   np.full(shape, float(egr_fraction)))

    @property
    def shape(self) -> tuple:
        """(number of rpm breakpoints, number of load breakpoints)."""
        return (len(self.rpm_breakpoints), len(self.load_breakpoints))

    def spark_offset_at(self, rpm, load):
        """Spark offset [deg] at engine speed ``rpm`` [rpm] and ECU load ``load`` [-] (bilinear, clamped)."""
        return bilinear_clamped(self.rpm_breakpoints, self.load_breakpoints, self.spark_offset_deg, rpm, load)

    def egr_fraction_at(self, rpm, load):
        """EGR mass fraction [-] added to the ECU map at (``rpm``, ``load``) (bilinear, clamped)."""
        return bilinear_clamped(self.rpm_breakpoints, self.load_breakpoints, self.egr_fraction, rpm, load)

    def check_total_egr(self, internal_egr_fraction, ecu_egr_map, field="CalibrationTables.egr_fraction"):
        """Refuse tables whose commanded dilution, swept internal EGR + ``ecu_egr_map(load)`` + table, leaves
        [0, :data:`MAX_TOTAL_EGR_FRACTION`], or whose external EGR (map + table) is negative, anywhere (module
        docstring), naming the speed, load and the sum."""
        loads = np.union1d(_CHECK_LOADS, self.load_breakpoints)
        ecu = np.asarray(ecu_egr_map(loads), dtype=float)
        for rpm in self.rpm_breakpoints:
            table = self.egr_fraction_at(np.full(loads.size, rpm), loads)
            total = internal_egr_fraction + ecu + table
            bad = (total < 0.0) | (total > MAX_TOTAL_EGR_FRACTION)
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                raise ValueError(
                    f"{field} at rpm = {rpm:g}, load = {loads[k]:.3g}: total EGR {total[k]:.4g} (internal "
                    f"{internal_egr_fraction:g} + ECU map {ecu[k]:.4g} + table {table[k]:.4g}) is not allowed: "
                    f"expected a total in [0, {MAX_TOTAL_EGR_FRACTION:g}]")
            negative = ecu + table < 0.0  # the engine core refuses a negative external (ECU + table) EGR
            if negative.any():
                k = int(np.flatnonzero(negative)[0])
                raise ValueError(
                    f"{field} at rpm = {rpm:g}, load = {loads[k]:.3g}: external EGR {ecu[k] + table[k]:.4g} (ECU map "
                    f"{ecu[k]:.4g} + table {table[k]:.4g}) is not allowed: expected the table to take off at most "
                    "the ECU map's EGR (external EGR >= 0)")

    def to_dict(self) -> dict:
        """The tables in the JSON file format (module docstring), without a description."""
        return {"format": FILE_FORMAT, "version": FILE_VERSION, "rpm_breakpoints": list(self.rpm_breakpoints),
                "load_breakpoints": list(self.load_breakpoints),
                "spark_offset_deg": [list(r) for r in self.spark_offset_deg],
                "egr_fraction": [list(r) for r in self.egr_fraction]}

    @property
    def sha256(self) -> str:
        """SHA-256 of the canonical JSON of :meth:`to_dict` (sorted keys, no spaces): the tables' identity."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def metadata(self) -> dict:
        """What a run's outputs record of the tables: sha256, shape and the content."""
        return {"sha256": self.sha256, "shape": list(self.shape), "tables": self.to_dict()}


def load_calibration_tables(path) -> CalibrationTables:
    """Read and validate a calibration-table JSON file (module docstring); errors name the file and field."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the calibration tables: {exc.strerror or exc}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a JSON object with the keys {_KEYS}")
    unknown = sorted(set(data) - set(_KEYS) - {"description"})
    missing = [k for k in _KEYS if k not in data]
    if unknown or missing:
        what = f"unknown key {unknown[0]!r}" if unknown else f"missing key {missing[0]!r}"
        raise ValueError(f"{path}: {what}: expected the keys {_KEYS} (and optionally 'description')")
    if data["format"] != FILE_FORMAT or data["version"] != FILE_VERSION:
        raise ValueError(f"{path}: field 'format'/'version': value {data['format']!r}/{data['version']!r} is not "
                         f"allowed: expected {FILE_FORMAT!r}/{FILE_VERSION}")
    try:
        return CalibrationTables(data["rpm_breakpoints"], data["load_breakpoints"], data["spark_offset_deg"],
                                 data["egr_fraction"])
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None

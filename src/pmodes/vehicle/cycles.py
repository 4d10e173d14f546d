"""Drive cycles (speed traces) and dyno traces: the bundled standard cycles, user CSV files, validation.

A drive cycle is a target vehicle speed sampled at 1 Hz from t = 0 s to the end of the cycle, the
convention of the bundled files (``pmodes/data/drive_cycles/README.md``): a cycle of duration D seconds
has D + 1 samples, and its distance is the trapezoidal integral of speed,

    distance_m = sum_i (v_i + v_{i+1}) / 2 * (t_{i+1} - t_i).

The 21 bundled cycles (EPA, UNECE/EU, GTR 15, Artemis) keep the attribution and licences listed in that
README and in ``LICENSES.md`` next to it.

User traces
-----------
``read_cycle_csv`` reads a ``time_s,speed_mps`` file (UTF-8 text; another file is refused naming it). Every
value is checked: a NaN or infinite value, a negative speed, or a time stamp that does not increase strictly
raises ``ValueError`` naming the file, the field, the data row (1-based, the header not counted; the file line
is row + 1) and the value. A trace at 1 Hz keeps its data rows (``DriveCycle.rows``) for later messages, such as
a speed the vehicle cannot reach (:func:`pmodes.drive.simulation.check_trace_speeds`). A trace that is not
sampled at 1 Hz from an integer start is resampled (``resample=True``, the default):

1. time is shifted so the first sample is at t = 0 s;
2. speed is linearly interpolated onto the integer seconds 0, 1, ..., floor(t_end) (a fractional tail after
   the last whole second is dropped);

linear interpolation keeps the trace continuous and never creates negative speeds. With
``resample=False`` a trace that is not already at 1 Hz is an error.

Dyno traces
-----------
For engine-only runs a dyno trace gives engine speed and fuel flow per second (columns ``time_s, rpm,
fuel_flow_g_per_s`` and optionally ``air_fuel_ratio``, ``inlet_pressure_pa``). It is validated and
resampled by the same rules; every column must be finite and non-negative, AFR and inlet pressure strictly
positive.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = [
    "DriveCycle",
    "DynoTrace",
    "available_cycles",
    "load_cycle",
    "read_cycle_csv",
    "read_dyno_trace_csv",
    "STANDARD_CYCLE_NAMES",
]


#: Names of the 21 bundled standard cycles (file stems under ``pmodes/data/drive_cycles``), sorted.
STANDARD_CYCLE_NAMES: tuple[str, ...] = (
    "artemis_motorway130",
    "artemis_motorway150",
    "artemis_rural",
    "artemis_urban",
    "ece15",
    "eudc",
    "ftp75",
    "hudds",
    "hwfet",
    "im240",
    "jp1015",
    "la92",
    "nedc",
    "nycc",
    "sc03",
    "udds",
    "us06",
    "wltc1",
    "wltc2",
    "wltc3a",
    "wltc3b",
)


@dataclass(frozen=True, eq=False)
class DriveCycle:
    """A vehicle speed trace sampled at 1 Hz.

    Parameters
    ----------
    name : str
        Cycle name (file stem for bundled cycles, commute name for commutes).
    time_s : numpy.ndarray
        Time stamps [s], 0, 1, 2, ..., duration_s (duration_s + 1 samples).
    speed_mps : numpy.ndarray
        Target vehicle speed [m/s] at each time stamp, finite and >= 0.
    source : str
        Where the trace came from (a path, ``"bundled"``, or a commute recipe).
    rows : numpy.ndarray or None
        The file's data row (1-based) of each sample, for messages; None when the trace was resampled or not
        read from a file.
    """

    name: str
    time_s: np.ndarray
    speed_mps: np.ndarray
    source: str = ""
    rows: np.ndarray | None = None

    def __post_init__(self):
        time_s = np.asarray(self.time_s, dtype=np.float64)
        speed_mps = np.asarray(self.speed_mps, dtype=np.float64)
        if time_s.ndim != 1 or time_s.shape != speed_mps.shape or time_s.size < 2:
            raise ValueError(f"{self.name}: time_s and speed_mps must be 1-D arrays of equal length >= 2")
        time_s.setflags(write=False)
        speed_mps.setflags(write=False)
        object.__setattr__(self, "time_s", time_s)
        object.__setattr__(self, "speed_mps", speed_mps)

    @property
    def duration_s(self) -> float:
        """Cycle duration [s]: last time stamp minus first."""
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def distance_km(self) -> float:
        """Distance [km], trapezoidal integral of speed over time."""
        return float(np.sum(0.5 * (self.speed_mps[1:] + self.speed_mps[:-1]) * np.diff(self.time_s)) / 1000.0)

    @property
    def mean_speed_kmh(self) -> float:
        """Mean speed over the whole cycle, stops included [km/h]."""
        return 3.6 * 1000.0 * self.distance_km / self.duration_s

    @property
    def max_speed_kmh(self) -> float:
        """Highest speed of the trace [km/h]."""
        return 3.6 * float(np.max(self.speed_mps))

    def __len__(self) -> int:
        return int(self.time_s.size)

    def __eq__(self, other):
        if not isinstance(other, DriveCycle):
            return NotImplemented
        return (
            self.name == other.name
            and np.array_equal(self.time_s, other.time_s)
            and np.array_equal(self.speed_mps, other.speed_mps)
        )

    __hash__ = None


@dataclass(frozen=True, eq=False)
class DynoTrace:
    """An engine dyno trace at 1 Hz, for engine-only runs.

    Parameters
    ----------
    name : str
        Trace name (file stem).
    time_s : numpy.ndarray
        Time stamps [s], 0, 1, 2, ...
    engine_speed_rpm : numpy.ndarray
        Engine speed [rev/min] (the ``rpm`` column).
    fuel_flow_g_per_s : numpy.ndarray
        Fuel mass flow [g/s].
    air_fuel_ratio : numpy.ndarray or None
        Air-fuel mass ratio [-], when the file gives it.
    inlet_pressure_pa : numpy.ndarray or None
        Intake manifold pressure [Pa], when the file gives it.
    source : str
        Path of the file.
    """

    name: str
    time_s: np.ndarray
    engine_speed_rpm: np.ndarray
    fuel_flow_g_per_s: np.ndarray
    air_fuel_ratio: np.ndarray | None = None
    inlet_pressure_pa: np.ndarray | None = None
    source: str = ""

    @property
    def duration_s(self) -> float:
        """Trace duration [s]."""
        return float(self.time_s[-1] - self.time_s[0])

    def __len__(self) -> int:
        return int(self.time_s.size)


def _cycle_dir():
    return resources.files("pmodes").joinpath("data", "drive_cycles")


_CACHE: dict[str, DriveCycle] = {}


def load_standard_cycle(name: str) -> DriveCycle:
    """Load one of the bundled standard cycles (:data:`STANDARD_CYCLE_NAMES`; case-insensitive, ``.csv``
    allowed). Commutes too: :func:`pmodes.vehicle.load_cycle`.

    Returns
    -------
    DriveCycle
        The cycle (arrays are read-only and cached; the cycle is immutable).

    Raises
    ------
    KeyError
        If ``name`` is not a bundled standard cycle.
    """
    key = str(name).lower().removesuffix(".csv")
    if key in _CACHE:
        return _CACHE[key]
    if key not in STANDARD_CYCLE_NAMES:
        raise KeyError(f"unknown standard drive cycle {name!r}; available: {', '.join(STANDARD_CYCLE_NAMES)}")
    with resources.as_file(_cycle_dir().joinpath(f"{key}.csv")) as path:
        cycle = read_cycle_csv(path, name=key, resample=False)
    cycle = DriveCycle(key, cycle.time_s, cycle.speed_mps, source=f"bundled:drive_cycles/{key}.csv", rows=cycle.rows)
    _CACHE[key] = cycle
    return cycle


# --------------------------------------------------------------------------------------------- reading


def _fail(path, field, row, value, reason):
    raise ValueError(f"{path}: field {field!r}, row {row}: value {value!r}: {reason}")


def _read_columns(path, required, optional=()):
    """Read a CSV with a header into float columns, validating finiteness; rows are 1-based data rows."""
    path = os.fspath(path)
    try:
        return _read_text_columns(path, required, optional)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(f"{path}: not a readable CSV text file ({exc})") from None


def _read_text_columns(path, required, optional):
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.reader(handle)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise ValueError(f"{path}: empty file (expected a header with {', '.join(required)})") from None
        for field in required:
            if field not in header:
                _fail(path, field, "header", None, f"required column missing from the header {header}")
        wanted = list(required) + [f for f in optional if f in header]
        index = {f: header.index(f) for f in wanted}
        columns = {f: [] for f in wanted}
        row = 0
        for row, record in enumerate(reader, start=1):
            if not record or all(not c.strip() for c in record):
                continue
            for field, col in index.items():
                text = record[col].strip() if col < len(record) else ""
                try:
                    value = float(text)
                except ValueError:
                    _fail(path, field, row, text, "not a number")
                if not math.isfinite(value):
                    _fail(path, field, row, text, "not finite (NaN or infinite)")
                columns[field].append((row, value))
    if sum(1 for _ in columns[required[0]]) < 2:
        raise ValueError(f"{path}: needs at least two data rows, found {len(columns[required[0]])}")
    rows = np.array([r for r, _ in columns[required[0]]], dtype=np.int64)
    arrays = {f: np.array([v for _, v in values], dtype=np.float64) for f, values in columns.items()}
    return path, rows, arrays


def _check_time(path, rows, time_s):
    steps = np.diff(time_s)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        k = int(bad[0]) + 1
        _fail(path, "time_s", int(rows[k]), float(time_s[k]),
              f"time must increase strictly (previous value {float(time_s[k - 1])!r})")


def _check_min(path, rows, field, values, minimum, strict=False):
    bad = np.flatnonzero(values <= minimum if strict else values < minimum)
    if bad.size:
        k = int(bad[0])
        relation = ">" if strict else ">="
        _fail(path, field, int(rows[k]), float(values[k]), f"must be {relation} {minimum}")


def _is_1hz(time_s):
    return time_s[0] == 0.0 and np.array_equal(time_s, np.arange(time_s.size, dtype=np.float64))


def _resample_1hz(time_s, columns):
    """Shift to t = 0 and linearly interpolate every column onto whole seconds (module docstring)."""
    t = time_s - time_s[0]
    grid = np.arange(0.0, math.floor(t[-1] + 1e-9) + 1.0)
    return grid, {k: np.interp(grid, t, v) for k, v in columns.items()}


def read_cycle_csv(path, name: str | None = None, resample: bool = True) -> DriveCycle:
    """Read and validate a user speed trace with columns ``time_s,speed_mps``.

    Parameters
    ----------
    path : str or os.PathLike
        CSV file with a header; other columns are ignored.
    name : str, optional
        Cycle name; default the file stem.
    resample : bool
        Resample a trace that is not at 1 Hz onto whole seconds (module docstring). If False such a trace
        raises ``ValueError``.

    Returns
    -------
    DriveCycle

    Raises
    ------
    ValueError
        Naming file, field, row and value: a missing column, a non-numeric, NaN or infinite value, a
        negative speed, time that does not increase strictly, or (``resample=False``) a trace not at 1 Hz.
    """
    path, rows, cols = _read_columns(path, ("time_s", "speed_mps"))
    _check_time(path, rows, cols["time_s"])
    _check_min(path, rows, "speed_mps", cols["speed_mps"], 0.0)
    time_s, speed_mps = cols["time_s"], cols["speed_mps"]
    if not _is_1hz(time_s):
        if not resample:
            steps = np.flatnonzero(np.abs(np.diff(time_s) - 1.0) > 0)
            k = int(steps[0]) + 1 if steps.size else 0
            _fail(path, "time_s", int(rows[k]), float(time_s[k]), "trace is not sampled at 1 Hz from t = 0")
        time_s, res = _resample_1hz(time_s, {"speed_mps": speed_mps})
        speed_mps = res["speed_mps"]
        rows = None  # the samples are no longer the file's rows
        if time_s.size < 2:
            raise ValueError(f"{path}: trace shorter than 1 s after resampling to 1 Hz")
    return DriveCycle(name or Path(path).stem, time_s, speed_mps, source=str(path), rows=rows)


def read_dyno_trace_csv(path, name: str | None = None, resample: bool = True) -> DynoTrace:
    """Read and validate a dyno trace (``time_s, rpm, fuel_flow_g_per_s`` [, ``air_fuel_ratio``,
    ``inlet_pressure_pa``]).

    Parameters
    ----------
    path : str or os.PathLike
        CSV file with a header.
    name : str, optional
        Trace name; default the file stem.
    resample : bool
        As in :func:`read_cycle_csv`.

    Returns
    -------
    DynoTrace

    Raises
    ------
    ValueError
        Naming file, field, row and value: missing required column, NaN, negative rpm or fuel flow,
        non-positive AFR or inlet pressure, time not strictly increasing.
    """
    optional = ("air_fuel_ratio", "inlet_pressure_pa")
    path, rows, cols = _read_columns(path, ("time_s", "rpm", "fuel_flow_g_per_s"), optional)
    _check_time(path, rows, cols["time_s"])
    _check_min(path, rows, "rpm", cols["rpm"], 0.0)
    _check_min(path, rows, "fuel_flow_g_per_s", cols["fuel_flow_g_per_s"], 0.0)
    for field in optional:
        if field in cols:
            _check_min(path, rows, field, cols[field], 0.0, strict=True)
    time_s = cols.pop("time_s")
    if not _is_1hz(time_s):
        if not resample:
            _fail(path, "time_s", int(rows[0]), float(time_s[0]), "trace is not sampled at 1 Hz from t = 0")
        time_s, cols = _resample_1hz(time_s, cols)
    return DynoTrace(
        name=name or Path(path).stem,
        time_s=time_s,
        engine_speed_rpm=cols["rpm"],
        fuel_flow_g_per_s=cols["fuel_flow_g_per_s"],
        air_fuel_ratio=cols.get("air_fuel_ratio"),
        inlet_pressure_pa=cols.get("inlet_pressure_pa"),
        source=str(path),
    )

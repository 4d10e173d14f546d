"""``python -m pmodes drive``: JSON output, series CSV, plot, and clean errors (exit 2) on bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import pmodes
from pmodes.cli import main
from pmodes.vehicle import load_cycle

#: The bundled vehicle table (a real row to corrupt).
VEHICLE_HEADER_ROW = Path(pmodes.__file__).parent / "data" / "vehicles" / "vehicles.csv"


def write_trace(path, speeds, times=None):
    times = np.arange(len(speeds), dtype=float) if times is None else times
    with open(path, "w", newline="") as handle:
        w = csv.writer(handle)
        w.writerow(["time_s", "speed_mps"])
        for t, v in zip(times, speeds):
            w.writerow([t, v])
    return path


@pytest.fixture()
def trace_file(tmp_path):
    return write_trace(tmp_path / "trace.csv", load_cycle("udds").speed_mps[:121])


def test_cli_json_lists_one_object_per_vehicle_and_cycle(trace_file, tmp_path, capsys):
    series = tmp_path / "series.csv"
    plot = tmp_path / "run.png"
    rc = main(["drive", "--cycle-file", str(trace_file), "--step-deg", "2", "--json", "--series-out", str(series),
               "--plot", str(plot)])
    assert rc == 0
    records = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert len(records) == 1
    for key in ("vehicle_id", "cycle", "mpg", "fuel_l_per_100km", "distance_km", "co2_g_per_km", "no_g_per_km",
                "co_g_per_km", "hc_g_per_km"):
        assert key in records[0]
    assert records[0]["mpg"] > 0
    with open(series, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 120
    for column in ("time_s", "speed_mps", "rpm", "gear", "fuel_flow_g_per_s", "torque_nm", "no_ppm", "co_ppm",
                   "exhaust_temperature_k"):
        assert column in rows[0]
    assert plot.stat().st_size > 10_000


@pytest.mark.parametrize("bad, field", [
    ({"speeds": [0.0, 1.0, float("nan"), 2.0]}, "speed_mps"),
    ({"speeds": [0.0, 1.0, -2.0, 2.0]}, "speed_mps"),
    ({"speeds": [0.0, 1.0, 2.0, 2.0], "times": [0.0, 1.0, 1.0, 2.0]}, "time_s"),
])
def test_cli_bad_trace_exits_2_naming_file_field_and_row(tmp_path, capsys, bad, field):
    path = write_trace(tmp_path / "bad.csv", bad["speeds"], bad.get("times"))
    rc = main(["drive", "--cycle-file", str(path)])
    err = capsys.readouterr().err
    assert rc == 2
    assert "bad.csv" in err and field in err and "row 3" in err


def test_cli_vehicle_row_missing_required_field_exits_2(tmp_path, capsys):
    with open(VEHICLE_HEADER_ROW, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        row = next(reader)
        fields = reader.fieldnames
    row["test_mass_kg"] = ""
    path = tmp_path / "vehicles.csv"
    with open(path, "w", newline="", encoding="utf-8") as handle:
        w = csv.DictWriter(handle, fieldnames=fields)
        w.writeheader()
        w.writerow(row)
    rc = main(["drive", "--cycle", "udds", "--vehicle-file", str(path)])
    err = capsys.readouterr().err
    assert rc == 2 and "test_mass_kg" in err and "row 1" in err and "vehicles.csv" in err


def test_cli_unknown_cycle_exits_2(capsys):
    assert main(["drive", "--cycle", "no_such_cycle"]) == 2
    assert "no_such_cycle" in capsys.readouterr().err


def test_cli_dyno_file_runs_engine_only(tmp_path, capsys):
    path = tmp_path / "dyno.csv"
    with open(path, "w", newline="") as handle:
        w = csv.writer(handle)
        w.writerow(["time_s", "rpm", "fuel_flow_g_per_s", "air_fuel_ratio"])
        for t in range(31):
            w.writerow([t, 1500 + 20 * t, 0.5 + 0.02 * t, 14.7])
    series = tmp_path / "dyno_series.csv"
    assert main(["drive", "--dyno-file", str(path), "--step-deg", "2", "--json", "--series-out", str(series)]) == 0
    records = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert records[0]["cycle"] == "dyno" and records[0]["distance_km"] == 0.0
    with open(series, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert abs(float(rows[10]["fuel_flow_g_per_s"]) - 0.7) < 1e-9
    assert abs(float(rows[10]["air_fuel_ratio"]) - 14.7) < 1e-6

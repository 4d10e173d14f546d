"""Calibration tables (spark offset, extra EGR over speed x load): loading, validation, the bilinear lookup,
and their effect on a drive run (a uniform table is the scalar offset; more EGR, less NO; recorded metadata)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pmodes import drive
from pmodes.cli import main
from pmodes.drive.calibration_tables import (
    DEFAULT_LOAD_BREAKPOINTS,
    DEFAULT_RPM_BREAKPOINTS,
    CalibrationTables,
    bilinear_clamped,
    bilinear_weights,
    load_calibration_tables,
)
from pmodes.vehicle import DriveCycle, load_cycle

EXAMPLE = Path(__file__).resolve().parents[1] / "conf" / "calibration" / "example.json"


@pytest.fixture(scope="module")
def udds():
    return load_cycle("udds")


@pytest.fixture(scope="module")
def udds_300(udds):
    return DriveCycle("udds_300", udds.time_s[:301], udds.speed_mps[:301])


def write(path, **changes):
    data = json.loads(EXAMPLE.read_text())
    data.update(changes)
    for key in [k for k, v in changes.items() if v is None]:
        del data[key]
    path.write_text(json.dumps(data))
    return path


# ------------------------------------------------------------------------------------------- loading
def test_the_example_file_loads_as_8_by_8_tables_on_the_default_breakpoints():
    tables = load_calibration_tables(EXAMPLE)
    assert tables.shape == (8, 8)
    assert tables.rpm_breakpoints == DEFAULT_RPM_BREAKPOINTS and tables.load_breakpoints == DEFAULT_LOAD_BREAKPOINTS
    assert tables.spark_offset_deg[0][2] == -3.0 and tables.egr_fraction[0][2] == 0.03
    drive.DriveSettings(calibration=tables)  # the total EGR is within bounds at the nominal internal EGR


def test_to_dict_round_trips_and_the_sha256_is_the_content(tmp_path):
    tables = load_calibration_tables(EXAMPLE)
    again = load_calibration_tables(write(tmp_path / "t.json", description=None, **tables.to_dict()))
    assert again == tables and again.sha256 == tables.sha256
    changed = CalibrationTables(tables.rpm_breakpoints, tables.load_breakpoints,
                                np.asarray(tables.spark_offset_deg) - 0.5, tables.egr_fraction)
    assert changed.sha256 != tables.sha256
    assert len(tables.sha256) == 64 and hash(tables) == hash(again)  # hashable, as every DriveSettings field


# ------------------------------------------------------------------------------------------ validation
@pytest.mark.parametrize("change, field, allowed", [
    ({"rpm_breakpoints": [700, 1000, 1000, 1600, 2000, 2500, 3200, 4500]}, "rpm_breakpoints",
     "strictly increasing"),
    ({"load_breakpoints": [0.0, 0.1, 0.2, 0.3, 0.4, 0.55, 0.75, 1.2]}, "load_breakpoints", "within [0, 1]"),
    ({"rpm_breakpoints": [700, 1000, float("nan"), 1600, 2000, 2500, 3200, 4500]}, "rpm_breakpoints", "finite"),
    ({"spark_offset_deg": [[0.0] * 8] * 7}, "spark_offset_deg", "expected shape (8, 8)"),
    ({"egr_fraction": [[0.0] * 7] * 8}, "egr_fraction", "expected shape (8, 8)"),
    ({"spark_offset_deg": [[0.0] * 8] * 7 + [[0.0] * 7 + [25.0]]}, "spark_offset_deg[7][7] = 25.0",
     "[-20, 20] deg"),
    ({"spark_offset_deg": [[0.0] * 8] * 7 + [[float("nan")] + [0.0] * 7]}, "spark_offset_deg[7][0] = nan",
     "finite"),
    ({"egr_fraction": [[0.0] * 8] * 3 + [[0.0, 0.0, -0.5] + [0.0] * 5] + [[0.0] * 8] * 4},
     "egr_fraction[3][2] = -0.5", "[-0.4, 0.4]"),
])
def test_bad_tables_are_refused_naming_field_value_and_what_is_allowed(tmp_path, change, field, allowed):
    path = write(tmp_path / "bad.json", **change)
    with pytest.raises(ValueError) as info:
        load_calibration_tables(path)
    message = str(info.value)
    assert str(path) in message and f"CalibrationTables.{field}" in message and allowed in message


def test_a_total_egr_above_0_4_is_refused_by_drive_settings_naming_where():
    """Swept internal EGR 0.05 + ECU map (0.20 at half load) + table 0.2 = 0.45 > 0.4 at u = 0.5."""
    tables = CalibrationTables.uniform(egr_fraction=0.2)
    with pytest.raises(ValueError) as info:
        drive.DriveSettings(calibration=tables)
    message = str(info.value)
    assert "DriveSettings.calibration.egr_fraction" in message and "total EGR" in message
    assert "[0, 0.4]" in message and "rpm = 700" in message
    drive.DriveSettings(calibration=CalibrationTables.uniform(egr_fraction=0.1))  # 0.35 at most: fine


def test_a_negative_total_egr_is_refused():
    """At closed throttle the ECU map is 0: internal 0.05 + table -0.1 < 0."""
    with pytest.raises(ValueError, match=r"load = 0: total EGR -0.05 .* not allowed: expected a total in \[0, 0.4\]"):
        drive.DriveSettings(calibration=CalibrationTables.uniform(egr_fraction=-0.1))


@pytest.mark.parametrize("text, what", [
    ("{not json", "not valid JSON"),
    ('{"format": "pmodes-calibration-tables"}', "missing key 'version'"),
    ("[1, 2]", "expected a JSON object"),
])
def test_unreadable_or_incomplete_files_are_refused(tmp_path, text, what):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(ValueError, match=what):
        load_calibration_tables(path)


def test_unknown_keys_and_formats_are_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown key 'spark_offset'"):
        load_calibration_tables(write(tmp_path / "a.json", spark_offset=[[0.0]]))
    with pytest.raises(ValueError, match="field 'format'/'version'"):
        load_calibration_tables(write(tmp_path / "b.json", version=2))
    with pytest.raises(ValueError, match="cannot read"):
        load_calibration_tables(tmp_path / "missing.json")


def test_drive_settings_refuses_a_non_table_calibration():
    with pytest.raises(ValueError, match="DriveSettings.calibration = dict is not allowed"):
        drive.DriveSettings(calibration={"spark_offset_deg": -5})


# --------------------------------------------------------------------------------------- bilinear lookup
def test_bilinear_lookup_matches_hand_computed_values_and_clamps_at_the_edges():
    rpm = (1000.0, 2000.0)
    load = (0.0, 0.5, 1.0)
    table = [[0.0, 2.0, 4.0],
             [10.0, 14.0, 20.0]]
    # (1500 rpm, 0.25): halfway in both -> mean of the four corners 0, 2, 10, 14 = 6.5
    # (1250 rpm, 0.75): low row 2 + 0.5 (4 - 2) = 3; high row 14 + 0.5 (20 - 14) = 17; 3 + 0.25 (17 - 3) = 6.5
    # (2000 rpm, 0.5): a node, 14; (500 rpm, -1): clamped to (1000, 0), 0; (9000 rpm, 2): clamped to (2000, 1), 20
    # (3000 rpm, 0.25): clamped in speed to 2000 -> 10 + 0.5 (14 - 10) = 12
    x = np.array([1500.0, 1250.0, 2000.0, 500.0, 9000.0, 3000.0])
    y = np.array([0.25, 0.75, 0.5, -1.0, 2.0, 0.25])
    expected = np.array([6.5, 6.5, 14.0, 0.0, 20.0, 12.0])
    assert np.allclose(bilinear_clamped(rpm, load, table, x, y), expected, rtol=0, atol=1e-12)
    tables = CalibrationTables(rpm, load, table, np.zeros((2, 3)))
    assert np.allclose(tables.spark_offset_at(x, y), expected, rtol=0, atol=1e-12)


def test_a_uniform_table_returns_its_value_exactly():
    tables = CalibrationTables.uniform(spark_offset_deg=-5.0, egr_fraction=0.01)
    rng = np.random.default_rng(0)
    rpm, load = rng.uniform(300.0, 7000.0, 1000), rng.uniform(-0.2, 1.2, 1000)
    assert np.all(tables.spark_offset_at(rpm, load) == -5.0) and np.all(tables.egr_fraction_at(rpm, load) == 0.01)


# --------------------------------------------------------------------------------------------- in a run
def _same_series(a, b):
    """The series columns that differ (NaN equal to NaN)."""
    return [k for k in a.series
            if not np.array_equal(a.series[k], b.series[k], equal_nan=a.series[k].dtype.kind == "f")]


@pytest.mark.parametrize("mode", ["open", "closed"])
def test_a_uniform_minus_5_deg_table_reproduces_the_scalar_offset_run(udds, udds_300, mode):
    """The table's offset adds to the scalar one: a uniform -5 deg table at offset 0 is the -5 deg scalar run,
    bitwise (UDDS closed loop; its first 300 s open loop)."""
    cycle = udds if mode == "closed" else udds_300
    scalar = drive.simulate(cycle, settings=drive.DriveSettings(spark_offset_deg=-5.0, torque_control=mode))
    table = drive.simulate(cycle, settings=drive.DriveSettings(
        calibration=CalibrationTables.uniform(spark_offset_deg=-5.0), torque_control=mode))
    assert not _same_series(scalar, table)
    assert scalar.totals["no_g"] == table.totals["no_g"]


def test_extra_egr_lowers_no_at_the_same_torque(udds_300):
    """Dilution lowers the burned-gas temperature and so the Zeldovich NO (physics.md §14 trend): +0.05 EGR
    everywhere (on top of the ECU map at the load of each second) lowers the cycle NO; the torque-based ECU
    opens the throttle for the air the EGR displaces."""
    base = drive.simulate(udds_300, settings=drive.DriveSettings(torque_control="closed"))
    more = drive.simulate(udds_300, settings=drive.DriveSettings(
        torque_control="closed", calibration=CalibrationTables.uniform(egr_fraction=0.05)))
    assert more.totals["no_g"] < base.totals["no_g"]
    s, b = more.series, base.series
    fired = (b["fuel_flow_g_per_s"] > 0.0) & (b["torque_demand_nm"] > 0.0)
    ecu_map = drive.external_egr(s["load_fraction"], 0.05)  # at the load the closed loop settled on
    assert np.allclose(s["external_egr_fraction"], ecu_map + 0.05, rtol=0, atol=1e-12)
    assert np.mean(s["inlet_pressure_pa"][fired] > b["inlet_pressure_pa"][fired]) > 0.9


def test_the_run_records_the_tables_and_the_cli_json_names_file_sha256_and_shape(udds_300, tmp_path, capsys):
    tables = load_calibration_tables(EXAMPLE)
    result = drive.simulate(udds_300, settings=drive.DriveSettings(calibration=tables))
    meta = result.metadata()
    assert meta["torque_control"] == "open"
    assert meta["calibration"]["sha256"] == tables.sha256 and meta["calibration"]["shape"] == [8, 8]
    assert meta["calibration"]["tables"]["spark_offset_deg"] == [list(r) for r in tables.spark_offset_deg]
    trace = tmp_path / "trace.csv"
    rows = zip(udds_300.time_s[:61], udds_300.speed_mps[:61])
    trace.write_text("time_s,speed_mps\n" + "".join(f"{t},{v}\n" for t, v in rows))
    assert main(["drive", "--cycle-file", str(trace), "--calibration", str(EXAMPLE), "--json"]) == 0
    record = json.loads(capsys.readouterr().out.strip().splitlines()[-1])[0]
    assert record["calibration"] == {"file": str(EXAMPLE), "sha256": tables.sha256, "shape": [8, 8]}


def test_the_cli_refuses_a_bad_table_file_with_exit_2(tmp_path, capsys):
    bad = write(tmp_path / "bad.json", spark_offset_deg=[[30.0] * 8] * 8)
    assert main(["drive", "--cycle", "udds", "--calibration", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "spark_offset_deg[0][0] = 30.0 is not allowed" in err
    too_much = write(tmp_path / "egr.json", egr_fraction=[[0.3] * 8] * 8)
    assert main(["drive", "--cycle", "udds", "--calibration", str(too_much)]) == 2
    assert f"--calibration {too_much}" in capsys.readouterr().err


def test_a_table_taking_off_more_than_the_ecu_map_s_egr_is_refused():
    """At closed throttle the ECU map is 0 (4u(1-u)): a table of -0.03 leaves the total at 0.02 >= 0 but asks
    the EGR valve for a negative flow, which the engine core refuses; say so before any run."""
    with pytest.raises(ValueError, match=r"load = 0: external EGR -0.03 .* not allowed"):
        drive.DriveSettings(calibration=CalibrationTables.uniform(egr_fraction=-0.03))


def test_bilinear_weights_reproduce_the_lookup():
    rng = np.random.default_rng(3)
    table = rng.uniform(-5.0, 5.0, (8, 8))
    rpm, load = rng.uniform(300.0, 6000.0, 40), rng.uniform(-0.2, 1.2, 40)  # inside and outside (clamped)
    weights = bilinear_weights(DEFAULT_RPM_BREAKPOINTS, DEFAULT_LOAD_BREAKPOINTS, rpm, load)
    assert weights.shape == (40, 64) and np.allclose(weights.sum(axis=1), 1.0) and (weights >= 0.0).all()
    assert np.allclose(weights @ table.ravel(),
                       bilinear_clamped(DEFAULT_RPM_BREAKPOINTS, DEFAULT_LOAD_BREAKPOINTS, table, rpm, load),
                       rtol=0, atol=1e-12)

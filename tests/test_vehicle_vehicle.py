"""Vehicle rows: loading, derived values, and errors for bad rows (pmodes.vehicle.vehicle)."""

import csv
import math

import numpy as np
import pytest

from pmodes.vehicle import Vehicle, load_vehicles, progressive_gear_ratios, read_vehicles_csv
from pmodes.vehicle.vehicle import RATIO_SPREAD_AUTOMATIC


@pytest.fixture(scope="module")
def vehicles():
    return load_vehicles()


def test_every_bundled_row_loads(vehicles):
    assert len(load_vehicles("gasoline")) == 311
    assert len(load_vehicles("diesel")) == 6
    assert len(vehicles) == 317 and len({v.vehicle_id for v in vehicles}) == 317
    assert sum(v.is_cvt for v in vehicles) == 63


def test_derived_values_are_sane(vehicles):
    for v in vehicles:
        assert 700 < v.test_mass_kg < 3500
        assert 0.01 * v.test_mass_kg < v.rotating_equivalent_mass_kg < 0.05 * v.test_mass_kg
        assert 0.25 < v.wheel_radius_m < 0.45 and 0.85 <= v.driveline_efficiency <= 0.95
        assert v.idle_rpm < v.rated_speed_rpm < v.redline_rpm
        assert 2.0 < v.final_drive_ratio < 7.0
        assert v.road_load_a_n > 0 and v.road_load_c_n_per_mps2 > 0
        assert v.engine_cylinders in (3, 4, 6, 8, 10, 12) and 0.9 < v.engine_displacement_l < 7.0
        # road load at 100 km/h of a passenger car to an off-road pickup: some 300-1,300 N
        speed = 100 / 3.6
        force = v.road_load_a_n + v.road_load_b_n_per_mps * speed + v.road_load_c_n_per_mps2 * speed**2
        assert 300 < force < 1300, v.vehicle_id
        if v.is_cvt:
            assert v.gear_ratios == () and 0.3 < v.cvt_ratio_min < v.cvt_ratio_max < 5.0
        else:
            ratios = np.array(v.gear_ratios)
            assert ratios.size == v.n_gears >= 4 and np.all(np.diff(ratios) < 0)  # descending
            steps = ratios[:-1] / ratios[1:]
            assert np.all(np.diff(steps) <= 1e-12)  # progressive: steps shrink towards top gear
            assert 0.3 < ratios[-1] < 1.3 and 2.0 < ratios[0] < 8.5
            # first gear reaches some 30-110 km/h at the redline
            first_gear_kmh = 3.6 * v.redline_rpm / v.engine_rpm_per_mps(ratios[0] * v.final_drive_ratio)
            assert 30.0 < first_gear_kmh < 110.0


def test_top_gear_rpm_at_60_mph_matches_n_v(vehicles):
    checked = 0
    for v in vehicles:
        if "n_v_ratio_rpm_per_mph" in v.derived_fields:
            continue
        rpm = v.engine_rpm_per_mps(v.overall_top_ratio) * 60 * 0.44704
        assert rpm == pytest.approx(60 * v.n_v_ratio_rpm_per_mph, rel=1e-9)
        checked += 1
    assert checked == 315


def test_turbo_inferred_from_specific_power(vehicles):
    explorer = next(v for v in vehicles if v.vehicle_id == "fastsim215_db06")  # 2.3 EcoBoost, 89 kW/L
    corolla = next(v for v in vehicles if v.vehicle_id == "fastsim215_db01")  # 1.8 NA, 55 kW/L
    assert explorer.is_turbocharged and not corolla.is_turbocharged
    for v in vehicles:
        assert v.is_turbocharged == (v.fuel == "diesel" or v.engine_specific_power_kw_per_l > 75.0)


def test_rows_without_data_get_documented_defaults(vehicles):
    a3 = next(v for v in vehicles if v.vehicle_id == "fastsim215_db08")  # diesel, no EPA test data
    assert a3.road_load_source == "physical"
    assert a3.road_load_a_n == pytest.approx(0.01 * a3.test_mass_kg * 9.81)
    assert a3.road_load_c_n_per_mps2 == pytest.approx(0.5 * 1.2 * 0.395 * 2.565)
    assert a3.transmission_kind == "automatic" and a3.launch_device == "clutch" and a3.n_gears == 6  # AM-S6
    assert a3.engine_cylinders == 4 and a3.engine_displacement_l == pytest.approx(112 / 55)
    for name in ("n_v_ratio_rpm_per_mph", "engine_displacement_l", "engine_cylinders", "road_load"):
        assert name in a3.derived_fields
    urus = next(v for v in vehicles if "Urus" in v.name)  # N/V 4.2 rpm/mph in the file: implausible
    assert urus.n_v_ratio_rpm_per_mph == 26.0 and "n_v_ratio_rpm_per_mph" in urus.derived_fields
    corolla = next(v for v in vehicles if v.vehicle_id == "fastsim215_db01")
    assert corolla.rotating_equivalent_mass_kg == pytest.approx(4 * 0.815 / 0.336**2)
    assert corolla.driveline_efficiency == 0.92 and corolla.accessory_power_w == 700.0


def test_progressive_ratio_set_has_requested_spread():
    ratios = progressive_gear_ratios(8, 0.67, RATIO_SPREAD_AUTOMATIC[8])
    assert ratios[-1] == pytest.approx(0.67) and ratios[0] / ratios[-1] == pytest.approx(7.0)
    assert progressive_gear_ratios(1, 0.8, 5.0) == (0.8,)


def _rows():
    from importlib import resources

    path = resources.files("pmodes").joinpath("data", "vehicles", "vehicles.csv")
    with resources.as_file(path) as p, open(p, newline="") as handle:
        reader = csv.DictReader(handle)
        return reader.fieldnames, list(reader)


@pytest.mark.parametrize("field", ["test_mass_kg", "engine_max_power_kw", "vehicle_id", "epa_target_coef_c_n_per_mps2"])
def test_missing_required_field_names_file_field_row_value(tmp_path, field):
    header, rows = _rows()
    rows = [dict(r) for r in rows[:6]]
    rows[4][field] = ""  # data row 5
    path = tmp_path / "fleet.csv"
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=header)
        writer.writeheader()
        writer.writerows(rows)
    with pytest.raises(ValueError) as info:
        read_vehicles_csv(path)
    message = str(info.value)
    assert str(path) in message and f"field {field!r}" in message and "row 5:" in message and "''" in message


def test_invalid_value_is_named():
    row = {"vehicle_id": "x", "fuel": "gasoline", "test_mass_kg": "-5", "engine_max_power_kw": "100",
           "epa_target_coef_a_n": "100", "epa_target_coef_b_n_per_mps": "0", "epa_target_coef_c_n_per_mps2": "0.4"}
    with pytest.raises(ValueError, match=r"my\.csv: field 'test_mass_kg', row 7: value '-5'"):
        Vehicle.from_row(row, file="my.csv", row_index=7)
    row["test_mass_kg"] = "1500"
    row["fuel"] = "hydrogen"
    with pytest.raises(ValueError, match="field 'fuel'"):
        Vehicle.from_row(row, file="my.csv", row_index=7)
    row["fuel"] = "gasoline"
    vehicle = Vehicle.from_row(row, file="my.csv", row_index=7)  # minimal row: everything else derived
    assert vehicle.transmission_kind == "automatic" and vehicle.n_gears == 6
    assert math.isclose(vehicle.engine_displacement_l, 100 / 65)

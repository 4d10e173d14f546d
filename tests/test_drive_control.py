"""The ECU's closed loops and the engine's warm-up in a drive run (issue 12 items 3-5), on the bundled traces."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pmodes import drive
from pmodes.cli import main
from pmodes.drive import lambda_control, warmup
from pmodes.vehicle import DriveCycle, load_cycle

STEP = 2.0


def piece(name="udds", length=400):
    cycle = load_cycle(name)
    speed = np.array(cycle.speed_mps[:length + 1])
    return DriveCycle(f"{name}_{length}", np.arange(speed.size, dtype=float), speed)


@pytest.fixture(scope="module")
def default_udds(tmp_path_factory):
    path = tmp_path_factory.mktemp("udds") / "udds.csv"
    assert main(["drive", "--cycle", "udds", "--step-deg", str(STEP), "--series-out", str(path)]) == 0
    import csv

    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    return {k: np.array([float(r[k]) if r[k] != "" else np.nan for r in rows]) for k in rows[0]}


def test_defaults_brake_the_engine_or_cut_fuel_when_the_demand_is_negative_above_idle(default_udds):
    s = default_udds
    above_idle = (s["torque_demand_nm"] < 0.0) & (s["rpm"] > drive.default_vehicle().idle_rpm + 1.0)
    braking = (s["brake_torque_nm"] < 0.0) | (s["fuel_cutoff"] == 1)
    assert above_idle.sum() > 100
    assert braking[above_idle].mean() >= 0.80


def test_fuelled_overrun_at_closed_throttle_takes_the_latest_spark_and_brakes(default_udds):
    from pmodes.drive.actuators import SPARK_LIMITS_DEG, fuelled_overrun, timing_command
    from pmodes.drive.vehicles import engine_and_maps, vehicle_fuel

    vehicle = drive.default_vehicle()
    _, maps = engine_and_maps(vehicle, vehicle_fuel(vehicle))
    rpm, load = np.array([1200.0, 1200.0, 1200.0, 1200.0]), np.array([0.0, 0.0, 0.3, 0.0])
    overrun = fuelled_overrun(np.array([-10.0, -10.0, -10.0, 5.0]), np.array([False, True, False, False]), load)
    assert overrun.tolist() == [True, False, False, False]  # cut-off, open throttle or a positive demand: not
    spark = timing_command(maps, rpm, load, 2.0, overrun)
    assert spark[0] == SPARK_LIMITS_DEG[0] + 2.0  # the swept offset still adds
    assert np.allclose(spark[1:], timing_command(maps, rpm, load, 2.0)[1:])
    # in the run: every fuelled negative-demand second at the closed-throttle pressure brakes the engine
    s = default_udds
    fuelled = ((s["torque_demand_nm"] < 0.0) & (s["fuel_cutoff"] == 0) & (s["load_fraction"] <= 0.0)
               & (s["rpm"] > vehicle.idle_rpm + 1.0))
    assert fuelled.sum() > 50
    assert np.all(s["spark_advance_deg_btdc"][fuelled] == SPARK_LIMITS_DEG[0])
    assert np.mean(s["brake_torque_nm"][fuelled] < 0.0) >= 0.9


def test_defaults_hold_phi_at_one_in_fuelled_seconds_outside_enrichment(default_udds):
    s = default_udds
    # enrichment starts at u = 0.85; the map's phi target interpolates it from the grid point below, u = 0.75
    fuelled = (s["fuel_flow_g_per_s"] > 0.0) & (s["load_fraction"] <= 0.75)
    within = np.abs(s["equivalence_ratio"][fuelled] - 1.0) <= 0.02
    assert fuelled.sum() > 500 and within.mean() >= 0.90


def test_idle_controller_holds_the_brake_torque_at_the_idle_demand(default_udds):
    s = default_udds
    idle = (np.abs(s["rpm"] - drive.default_vehicle().idle_rpm) < 1e-6) & (s["fuel_flow_g_per_s"] > 0.0)
    assert idle.sum() > 100
    error = np.abs(s["brake_torque_nm"][idle] - s["torque_demand_nm"][idle])
    assert np.median(error) < 0.5  # N m, of a ~5 N m accessory demand (it was +8 N m at the map's old floor)


@pytest.mark.parametrize("ambient_k, humidity", [(318.15, 0.9), (263.15, 0.1)])
def test_lambda_controller_holds_phi_within_one_percent_whatever_the_ambient(ambient_k, humidity):
    settings = drive.DriveSettings(ambient_temperature_k=ambient_k, relative_humidity=humidity,
                                   decel_fuel_cutoff=False)
    s = drive.simulate(piece(), drive.default_vehicle(), settings, step_deg=STEP).series
    warm_steady = (s["time_s"] >= 20.0) & (s["load_fraction"] <= 0.75)  # outside the (interpolated) enrichment
    assert np.all(np.abs(s["equivalence_ratio"][warm_steady] - 1.0) <= 0.01)
    assert abs(np.median(s["lambda_fuel_trim"][warm_steady]) - 1.0) > 0.002  # it had a humidity error to remove


def test_lambda_trim_converges_geometrically_with_the_documented_gain():
    n = 12
    fuel = np.full(n, 1.0)
    trim = lambda_control.closed_loop_fuel(fuel, np.full(n, 14.0), np.ones(n), 14.0 * 1.05, np.ones(n, bool))[1]
    error = 1.05 * trim - 1.0  # the measured phi error each second
    ratios = error[2:6] / error[1:5]
    assert np.allclose(ratios, 1.0 - lambda_control.INTEGRAL_GAIN, atol=0.03)


def test_cold_start_warms_the_coolant_to_the_thermostat_and_costs_fuel():
    cycle = piece(length=600)
    warm = drive.simulate(cycle, drive.default_vehicle(), drive.DriveSettings(), step_deg=STEP)
    cold = drive.simulate(cycle, drive.default_vehicle(), drive.DriveSettings(start_temperature_k=298.15),
                          step_deg=STEP)
    t_c = cold.series["coolant_temperature_k"]
    assert t_c[0] == pytest.approx(298.15) and np.all(np.diff(t_c) >= -1e-9)
    assert t_c[-1] == pytest.approx(warmup.THERMOSTAT_K)
    assert np.all(warm.series["coolant_temperature_k"] == warmup.THERMOSTAT_K)
    assert cold.series["wall_temperature_k"][0] == pytest.approx(298.15)
    assert 1.02 < cold.totals["fuel_kg"] / warm.totals["fuel_kg"] < 1.30


def test_oil_viscosity_follows_the_grade_points_and_friction_is_one_when_hot():
    for t_k, nu in warmup.OIL_VISCOSITY_CST:
        assert float(warmup.oil_viscosity_cst(t_k)) == pytest.approx(nu, rel=1e-9)
    assert float(warmup.cold_friction_factor(warmup.THERMOSTAT_K)) == pytest.approx(1.0)
    assert float(warmup.cold_friction_factor(263.15)) > float(warmup.cold_friction_factor(298.15)) > 1.3


def test_ftp75_follows_the_procedure_and_reports_three_bags(capsys):
    assert main(["drive", "--cycle", "ftp75", "--step-deg", "5", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)[0]
    assert record["cycle"] == "ftp75" and len(record["bag_mpg"]) == 3 and len(record["bag_fuel_kg"]) == 3
    bag1, bag2, bag3 = record["bag_mpg"]
    assert bag3 > bag1  # cold bag 1 is thirstier than the hot bag 3 on the same trace
    assert record["distance_km"] == pytest.approx(load_cycle("ftp75").distance_km, rel=1e-9)
    assert sum(record["bag_fuel_kg"]) == pytest.approx(record["fuel_kg"], rel=1e-9)


def test_start_temperature_out_of_range_is_refused_naming_the_option(capsys):
    assert main(["drive", "--cycle", "udds", "--start-temperature-k", "500"]) == 2
    assert "--start-temperature-k 500.0 is not allowed: expected a number in [230.0, 400.0]" in capsys.readouterr().err


def test_exhaust_back_pressure_spans_its_range_on_us06():
    # p_exh = p_amb + k mdot^2 T / p_amb with k from the rated back pressure (docs/physics.md §12: 1.0-1.25 bar
    # at part load, 1.3-1.6 bar at rated power); US06 takes the 2 L engine to ~85 of its 117 kW
    s = drive.simulate(load_cycle("us06"), drive.default_vehicle(), step_deg=5.0, n_slices=2).series
    fuelled = s["fuel_flow_g_per_s"] > 0.0
    assert s["exhaust_pressure_pa"][fuelled].max() >= 110.0e3
    assert np.percentile(s["exhaust_pressure_pa"][fuelled], 5) < 102.0e3

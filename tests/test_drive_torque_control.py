"""Torque-based ECU (``DriveSettings.torque_control = "closed"``): the delivered brake torque follows the demand
whatever the spark offset; at base spark it burns what the open-loop ECU burns; bad modes are refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pmodes import drive
from pmodes.cli import main
from pmodes.drive.maps import MIN_INLET_PRESSURE_PA
from pmodes.drive.torque_structure import next_inlet_pressure_pa
from pmodes.vehicle import DriveCycle, load_cycle


@pytest.fixture(scope="module")
def udds():
    return load_cycle("udds")


@pytest.fixture(scope="module")
def udds_runs(udds):
    """UDDS, default vehicle: (open, closed) at base spark and closed at 10 deg retard."""
    def run(**kw):
        return drive.simulate(udds, settings=drive.DriveSettings(**kw))
    return {"open_0": run(), "closed_0": run(torque_control="closed"),
            "closed_-10": run(torque_control="closed", spark_offset_deg=-10.0)}


def trackable_seconds(result):
    """The seconds a torque-based ECU can meet the demand in: fuelled (fuel flow > 0: a cut-off second has no
    combustion to control), positive demand (at zero or negative demand the throttle closes, engine braking, as
    in the open mode), not torque-limited by the driveline (demand above the nominal full-load curve) and with the
    inlet pressure strictly between the closed-throttle minimum and the full-load inlet pressure (a retarded
    engine's own full-load torque is below the nominal map's: there the ECU can only open fully)."""
    s = result.series
    p_full = result.maps.max_inlet_pressure(s["rpm"])
    return ((s["fuel_flow_g_per_s"] > 0.0) & (s["torque_demand_nm"] > 0.0) & ~s["torque_limited"]
            & (s["inlet_pressure_pa"] > MIN_INLET_PRESSURE_PA) & (s["inlet_pressure_pa"] < p_full))


def test_closed_mode_delivers_the_demand_within_1_percent_with_10_deg_retard(udds_runs):
    """Issue 17: with spark_offset_deg = -10 the closed mode delivers the demanded brake torque within 1 % on at
    least 95 % of the trackable seconds (:func:`trackable_seconds`), and those are nearly all the fuelled seconds
    with a positive demand (the test is not made easy by dropping seconds)."""
    result = udds_runs["closed_-10"]
    s = result.series
    counted = trackable_seconds(result)
    positive = (s["fuel_flow_g_per_s"] > 0.0) & (s["torque_demand_nm"] > 0.0)
    assert counted.sum() >= 0.95 * positive.sum()
    error = s["brake_torque_nm"][counted] / s["torque_demand_nm"][counted] - 1.0
    assert np.mean(np.abs(error) < 0.01) >= 0.95


def test_open_mode_does_not_track_the_demand_with_10_deg_retard(udds):
    """The open-loop ECU sets the throttle from the nominal torque map, so a spark offset moves the torque:
    the tracking of the closed mode is its own doing (fewer than 95 % of the seconds within 1 % open loop)."""
    result = drive.simulate(udds, settings=drive.DriveSettings(spark_offset_deg=-10.0))
    s = result.series
    counted = trackable_seconds(result)
    error = s["brake_torque_nm"][counted] / s["torque_demand_nm"][counted] - 1.0
    assert np.mean(np.abs(error) < 0.01) < 0.95


def test_closed_mode_at_base_spark_burns_the_open_loop_fuel(udds_runs):
    """At base spark and nominal conditions the open-loop throttle already meets the demand up to the torque
    map's interpolation error (both modes share the calibration state), so closing the loop must change the
    cycle fuel by less than 1 % and the cycle NO, which follows the load, by less than 5 %."""
    open_, closed = udds_runs["open_0"].totals, udds_runs["closed_0"].totals
    assert abs(closed["fuel_kg"] / open_["fuel_kg"] - 1.0) < 0.01
    assert abs(closed["no_g"] / open_["no_g"] - 1.0) < 0.05


def test_closed_mode_meets_the_demand_at_base_spark_and_idles_on_it(udds_runs):
    """The torque structure holds the idle too: the idle-air controller is off (factor 1) and the idle
    seconds meet their demand like the others (within 1 % on at least 95 %)."""
    result = udds_runs["closed_0"]
    s = result.series
    assert np.all(s["idle_air_factor"] == 1.0)
    counted = trackable_seconds(result)
    error = s["brake_torque_nm"][counted] / s["torque_demand_nm"][counted] - 1.0
    assert np.mean(np.abs(error) < 0.01) >= 0.95


def test_closed_mode_keeps_cut_off_and_negative_demand_seconds_as_in_open_mode(udds_runs):
    """Seconds without a positive fuelled demand keep the open-loop command: closed throttle, fuel cut alike."""
    o, c = udds_runs["open_0"].series, udds_runs["closed_0"].series
    assert np.array_equal(o["fuel_cutoff"], c["fuel_cutoff"])
    rest = ~((c["fuel_flow_g_per_s"] > 0.0) & (c["torque_demand_nm"] > 0.0))
    assert np.array_equal(o["inlet_pressure_pa"][rest], c["inlet_pressure_pa"][rest])


def test_closed_mode_runs_from_a_cold_start(udds):
    """Cold start: the demand includes the extra cold friction, which the closed mode meets as well."""
    short = DriveCycle("udds_300", udds.time_s[:301], udds.speed_mps[:301])
    result = drive.simulate(short, settings=drive.DriveSettings(torque_control="closed", start_temperature_k=293.15))
    s = result.series
    counted = trackable_seconds(result)
    error = s["brake_torque_nm"][counted] / s["torque_demand_nm"][counted] - 1.0
    assert counted.sum() > 100 and np.mean(np.abs(error) < 0.01) >= 0.95
    assert s["coolant_temperature_k"][-1] > s["coolant_temperature_k"][0]


@pytest.mark.parametrize("value", ["closd", "Closed", "", None, 1])
def test_an_unknown_torque_control_mode_is_refused_naming_field_value_and_modes(value):
    with pytest.raises(ValueError) as info:
        drive.DriveSettings(torque_control=value)
    message = str(info.value)
    assert "DriveSettings.torque_control" in message and repr(value) in message
    assert "'open'" in message and "'closed'" in message


def test_closed_mode_is_refused_with_the_dataset_transform(udds):
    with pytest.raises(ValueError, match=r"torque_control = 'closed' is not allowed with the dataset transform"):
        drive.simulate(udds, settings=drive.DriveSettings(torque_control="closed", fuel_flow_scale=1.2))


def test_cli_torque_control_flag(capsys, tmp_path):
    trace = tmp_path / "trace.csv"
    cycle = load_cycle("udds")
    rows = zip(cycle.time_s[:121], cycle.speed_mps[:121])
    trace.write_text("time_s,speed_mps\n" + "".join(f"{t},{v}\n" for t, v in rows))
    assert main(["drive", "--cycle-file", str(trace), "--torque-control", "closed", "--json"]) == 0
    record = json.loads(capsys.readouterr().out.strip().splitlines()[-1])[0]
    assert record["torque_control"] == "closed" and record["calibration"] is None
    assert main(["drive", "--cycle-file", str(trace), "--torque-control", "shut"]) == 2
    err = capsys.readouterr().err
    assert "--torque-control 'shut' is not allowed" in err and "'closed'" in err


# ------------------------------------------------------------------------------------ the secant step
def test_secant_step_solves_a_linear_torque_curve_and_respects_the_bounds():
    """T = a p - b: the analytic step with the true slope and any secant step land on the target; the result
    is clipped to [low, high]."""
    a, b = 1.2e-3, 20.0  # N m/Pa, N m
    p0, p1 = np.array([40e3, 40e3, 40e3]), np.array([45e3, 45e3, 45e3])
    target = np.array([50.0, 30.0, 500.0])
    low, high = np.full(3, 12e3), np.full(3, 95e3)
    first = next_inlet_pressure_pa(p0, a * p0 - b, target, np.full(3, a), low, high)
    assert np.allclose(first[:2], (target[:2] + b) / a) and first[2] == high[2]
    # a wrong analytic slope is replaced by the measured secant
    second = next_inlet_pressure_pa(p1, a * p1 - b, target, np.full(3, 0.8 * a), low, high, p0, a * p0 - b)
    assert np.allclose(second[:2], (target[:2] + b) / a)

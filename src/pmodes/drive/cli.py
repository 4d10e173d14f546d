"""``python -m pmodes drive``: simulate drive cycles (or an engine dyno trace) for one or more vehicles.

Examples::

    python -m pmodes drive --cycle udds --cycle hwfet --json
    python -m pmodes drive --cycle-file trace.csv --vehicle-file vehicles.csv --vehicle-id ID \
        --series-out series.csv --plot run.png
    python -m pmodes drive --dyno-file dyno.csv
    python -m pmodes drive --cycle udds --torque-control closed --calibration conf/calibration/example.json --json

Bad input (a trace with NaN, negative speed, non-monotone time or a speed the vehicle cannot reach below its
redline; a vehicle row missing a required field or repeating a vehicle id; an unreadable file; an unknown
cycle or vehicle id; an option out of range) prints one ``pmodes drive: ...`` line naming the file, field, row
and value, or the option and value (``--gear-ratio-scale 5.0 is not allowed: ...``), and exits with status 2.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import re

SUMMARY_KEYS = ("distance_km", "fuel_kg", "fuel_l_per_100km", "mpg", "co2_g_per_km", "no_g_per_km", "co_g_per_km",
                "hc_g_per_km", "soot_g_per_km", "duration_s", "torque_limited_s", "fuel_cutoff_s")


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("drive", help="simulate drive cycles second by second (vehicle + ECU + engine)")
    p.set_defaults(handler=run)
    src = p.add_mutually_exclusive_group()
    src.add_argument("--cycle", action="append", metavar="NAME",
                     help="bundled cycle or commute name (repeatable; default udds); ftp75 follows the FTP "
                          "procedure: cold start, bags 1-2, 10-minute soak, bag 3 hot (JSON: bag_mpg, bag_fuel_kg)")
    src.add_argument("--cycle-file", metavar="TRACE.csv", help="speed trace with columns time_s,speed_mps")
    src.add_argument("--dyno-file", metavar="DYNO.csv",
                     help="engine dyno trace: time_s,rpm,fuel_flow_g_per_s[,air_fuel_ratio,inlet_pressure_pa]")
    p.add_argument("--vehicle-file", metavar="VEHICLES.csv", help="vehicle file (format of vehicles.csv); "
                   "default the bundled vehicles")
    p.add_argument("--vehicle-id", "--vehicle", dest="vehicle_id", action="append", metavar="ID",
                   help="vehicle id (repeatable; default: all rows of --vehicle-file, else the default vehicle)")
    p.add_argument("--spark-offset-deg", type=float, help="spark offset from the ECU map [deg] "
                   "(gasoline vehicles)")
    p.add_argument("--injection-offset-deg", type=float, help="start-of-injection offset from the "
                   "diesel ECU map [deg, + = earlier] (diesel vehicles: a row whose fuel is diesel is driven with "
                   "the diesel engine)")
    p.add_argument("--gear-ratio-scale", type=float, help="scale of every gear ratio [-] (default 1)")
    p.add_argument("--ambient-temperature-k", type=float, help="ambient temperature [K] (default: the ECU's "
                   "nominal conditions, pmodes.drive.NOMINAL, as for every unset option)")
    p.add_argument("--relative-humidity", type=float, help="relative humidity [-]")
    p.add_argument("--internal-egr-fraction", type=float, help="internal EGR fraction [-]")
    p.add_argument("--compression-ratio", type=float, help="compression ratio (default: the engine's)")
    p.add_argument("--ambient-pressure-pa", type=float, help="ambient pressure [Pa]")
    p.add_argument("--shift-mode", help="economy, normal or sport (default economy, the validated schedule)")
    p.add_argument("--road-grade-fraction", type=float, help="road grade, rise over run [-]")
    p.add_argument("--wind-speed-mps", type=float, help="head wind [m/s]")
    p.add_argument("--decel-fuel-cutoff", action=argparse.BooleanOptionalAction, default=True,
                   help="cut fuel while coasting above idle (default on; --no-decel-fuel-cutoff: the paper "
                        "protocol, every second fuelled)")
    start = p.add_mutually_exclusive_group()
    start.add_argument("--cold-start", action="store_true",
                       help="start with the engine at the ambient temperature (default: fully warm)")
    start.add_argument("--start-temperature-k", type=float,
                       help="engine (coolant, oil, metal) temperature at the start [K] (default: fully warm)")
    p.add_argument("--torque-control", metavar="MODE",
                   help="open (default: the throttle follows the nominal torque map) or closed (torque-based ECU: "
                        "the inlet pressure is set so that the brake torque meets the demand whatever the spark "
                        "offset, EGR or calibration tables; gasoline vehicle runs)")
    p.add_argument("--calibration", metavar="FILE.json",
                   help="spark-offset and EGR tables over engine speed x load on top of the ECU maps "
                        "(format: pmodes.drive.calibration_tables; example conf/calibration/example.json); the JSON "
                        "output records the file, its tables' sha256 and shape")
    p.add_argument("--step-deg", type=float, default=1.0, help="engine crank-angle step [deg]")
    p.add_argument("--json", action="store_true", help="print one JSON list, an object per (vehicle, cycle)")
    p.add_argument("--series-out", metavar="FILE.csv", help="write the per-second series of the (first) run")
    p.add_argument("--plot", metavar="FILE.png", help="plot speed, rpm, gear, torque, fuel, NO, CO, T_exh vs time")


def _clean(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_series_csv(result, path) -> None:
    """Write ``result.series`` to a CSV, one row per second (units in the column names)."""
    names = list(result.series)
    columns = [result.series[n] for n in names]
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(names)
        for i in range(len(result)):
            writer.writerow([_format(c[i]) for c in columns])


def _format(value):
    if hasattr(value, "dtype") and value.dtype == bool:
        return int(value)
    v = float(value)
    return "" if not math.isfinite(v) else repr(v) if not v.is_integer() else str(int(v))


def plot_series(result, path) -> None:
    """Speed, rpm, gear, torque, fuel flow, NO, CO and exhaust temperature against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result.series
    panels = (("speed_mps", "speed [m/s]"), ("rpm", "engine speed [rpm]"), ("gear", "gear [-]"),
              ("torque_nm", "torque [N m]"), ("fuel_flow_g_per_s", "fuel flow [g/s]"), ("no_ppm", "NO [ppm]"),
              ("co_ppm", "CO [ppm]"), ("exhaust_temperature_k", "exhaust T [K]"))
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 14), sharex=True)
    for ax, (key, label) in zip(axes, panels):
        ax.plot(s["time_s"], s[key], lw=0.8, label=key)
        if key == "torque_nm":
            ax.plot(s["time_s"], s["brake_torque_nm"], lw=0.6, label="brake_torque_nm")
            ax.legend(loc="upper right", fontsize=7)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{result.vehicle.name} - {result.cycle_name}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args) -> int:
    from pmodes.cli import USER_ERRORS, report_user_errors
    from pmodes.engine import SimulationError

    return report_user_errors("drive", _run, args, USER_ERRORS + (SimulationError,))


#: Command-line options that set DriveSettings fields of the same name.
SETTINGS_OPTIONS = ("spark_offset_deg", "injection_offset_deg", "gear_ratio_scale", "ambient_temperature_k",
                    "relative_humidity", "internal_egr_fraction", "compression_ratio", "ambient_pressure_pa",
                    "shift_mode", "road_grade_fraction", "wind_speed_mps", "start_temperature_k", "torque_control")


def _settings(args):
    """DriveSettings from the options; a refusal names the option (``--gear-ratio-scale 5.0 is not allowed``)."""
    from pmodes import drive
    from pmodes.drive.calibration_tables import load_calibration_tables

    given = {name: getattr(args, name, None) for name in SETTINGS_OPTIONS}
    tables = None if getattr(args, "calibration", None) is None else load_calibration_tables(args.calibration)
    try:
        # unset options keep DriveSettings' own defaults (one definition of the nominal conditions)
        settings = drive.DriveSettings(**{k: v for k, v in given.items() if v is not None},
                                       decel_fuel_cutoff=bool(args.decel_fuel_cutoff), calibration=tables)
        if getattr(args, "cold_start", False):
            settings = dataclasses.replace(settings, start_temperature_k=settings.ambient_temperature_k)
        return settings
    except ValueError as exc:
        names = "|".join(SETTINGS_OPTIONS)
        message = re.sub(rf"(?:DriveSettings\.)?\b({names}) = ", lambda m: f"--{m.group(1).replace('_', '-')} ",
                         str(exc))
        if "DriveSettings.calibration" in message:
            message = f"--calibration {args.calibration}: {message}"
        raise ValueError(message) from None


def _check_timing_offsets(args, vehicles) -> None:
    """The timing offset flag must be the vehicle's: spark (gasoline) or start of injection (diesel)."""
    for vehicle in vehicles:
        if vehicle.fuel == "diesel":
            flag, value, use = "--spark-offset-deg", args.spark_offset_deg, "--injection-offset-deg"
        else:
            flag, value, use = "--injection-offset-deg", args.injection_offset_deg, "--spark-offset-deg"
        if value:  # unset or 0 is fine
            raise ValueError(f"{flag} {value:g} is not allowed for the {vehicle.fuel} vehicle {vehicle.vehicle_id!r}: "
                             f"use {use}")


def _run(args) -> int:
    from pmodes import drive
    from pmodes.engine.api import STEP_DEG_RANGE, check_number
    from pmodes.vehicle import load_cycle, load_vehicles, read_cycle_csv, read_dyno_trace_csv, read_vehicles_csv

    settings = _settings(args)
    check_number("--step-deg", args.step_deg, *STEP_DEG_RANGE, f"{STEP_DEG_RANGE[0]:g}-{STEP_DEG_RANGE[1]:g} deg")
    if args.dyno_file:
        cycles = [read_dyno_trace_csv(args.dyno_file)]
    elif args.cycle_file:
        cycles = [read_cycle_csv(args.cycle_file)]
    else:
        cycles = [load_cycle(name) for name in (args.cycle or ["udds"])]
    if args.vehicle_file:
        pool = read_vehicles_csv(args.vehicle_file)
        source = args.vehicle_file
        if not pool:
            raise ValueError(f"{source}: no vehicle rows (expected a header and one row per vehicle)")
    else:
        pool = load_vehicles()
        source = "the bundled vehicles"
    if args.vehicle_id:
        by_id = {v.vehicle_id: v for v in pool}
        missing = [i for i in args.vehicle_id if i not in by_id]
        if missing:
            raise ValueError(f"{source}: field 'vehicle_id': value {missing[0]!r}: no such vehicle")
        vehicles = [by_id[i] for i in args.vehicle_id]
    elif args.vehicle_file:
        vehicles = pool
    else:
        vehicles = [drive.default_vehicle()]
    _check_timing_offsets(args, vehicles)
    records = []
    first = None
    for vehicle in vehicles:
        for cycle in cycles:
            ftp = None
            if getattr(cycle, "name", "") == "ftp75" and not (args.cycle_file or args.dyno_file):
                ftp = drive.simulate_ftp75(vehicle, settings, step_deg=args.step_deg)
                result, totals = ftp.cold, ftp.totals
            else:
                result = drive.simulate(cycle, vehicle, settings, step_deg=args.step_deg)
                totals = result.totals
            first = first or result
            record = {"vehicle_id": vehicle.vehicle_id, "vehicle_name": vehicle.name,
                      "cycle": "ftp75" if ftp else result.cycle_name, "engine": result.maps.engine.name,
                      "fuel": vehicle.fuel, **result.metadata()}
            if record["calibration"] is not None:
                record["calibration"] = {"file": str(args.calibration),
                                         **{k: v for k, v in record["calibration"].items() if k != "tables"}}
            record.update({k: _clean(float(totals[k])) for k in SUMMARY_KEYS})
            if ftp is not None:
                record["bag_mpg"] = [_clean(float(x)) for x in ftp.bag_mpg]
                record["bag_fuel_kg"] = [float(x) for x in ftp.bag_fuel_kg]
            records.append(record)
            if not args.json:
                t = totals
                print(f"{vehicle.vehicle_id:<36} {record['cycle']:<14} {t['distance_km']:7.2f} km "
                      f"{t['fuel_l_per_100km']:6.2f} L/100km {t['mpg']:6.1f} mpg  CO2 {t['co2_g_per_km']:6.1f} "
                      f"NO {t['no_g_per_km']:6.3f} CO {t['co_g_per_km']:6.3f} HC {t['hc_g_per_km']:6.3f} "
                      f"soot {t['soot_g_per_km']:6.4f} g/km")
    if args.json:
        print(json.dumps(records))
    if args.series_out and first is not None:
        write_series_csv(first, args.series_out)
    if args.plot and first is not None:
        plot_series(first, args.plot)
    return 0

"""pmodes.drive: drive cycles second by second (vehicle, ECU, engine core), one idea per module.

Modules
    :mod:`~pmodes.drive.simulation`   :func:`simulate`, the per-second pipeline (its docstring describes it)
    :mod:`~pmodes.drive.settings`     :class:`DriveSettings`, the swept and scenario parameters (validated)
    :mod:`~pmodes.drive.result`       :class:`DriveResult`
    :mod:`~pmodes.drive.columns`      the series columns (ML inputs and targets, engine outputs, ...)
    :mod:`~pmodes.drive.vehicles`     default vehicles, the drive model's vehicle defaults, engine and fuel
    :mod:`~pmodes.drive.nominal`      :data:`NOMINAL`, the conditions the ECU is calibrated at
    :mod:`~pmodes.drive.maps`         :class:`EcuMaps`: the calibrated tables, their grid and lookups
    :mod:`~pmodes.drive.actuators`    the ECU's schedules: boost, inlet pressure, phi target, EGR, timing
    :mod:`~pmodes.drive.air`          charge temperature and trapped air (speed-density)
    :mod:`~pmodes.drive.calibration`  :func:`engine_for`, :func:`calibrate` (MBT runs, boost sizing, cache)
    :mod:`~pmodes.drive.fuel_economy` fuel litres, mpg, totals, :func:`energy_balance`
    :mod:`~pmodes.drive.lambda_control` the lambda (O2-sensor) controller: closed-loop fuel trim
    :mod:`~pmodes.drive.warmup`       coolant warm-up, cylinder wall, cold friction, soak
    :mod:`~pmodes.drive.transient`    the engine cycles in time order: own residual heat, idle-speed control
    :mod:`~pmodes.drive.ftp`          :func:`simulate_ftp75`, the FTP-75 procedure (cold start, soak, bags)
    :mod:`~pmodes.drive.torque_structure` the torque-based ECU (``torque_control = "closed"``): secant steps
    :mod:`~pmodes.drive.calibration_tables` :class:`CalibrationTables`: spark/EGR tables over speed x load
    :mod:`~pmodes.drive.retard_baseline` :func:`uniform_retard_for_no_limit`, the uniform-retard NO baseline
    :mod:`~pmodes.drive.cli`          ``python -m pmodes drive``

The humidity formulas are :mod:`pmodes.thermo.humidity`. The time constants of the carried state
(``WALL_TAU_S``, ``RESIDUAL_TAU_S``, ``TRANSFORM_AIR_ITERATIONS``) are globals of
:mod:`pmodes.drive.simulation`, read there at call time; ``pmodes.drive.WALL_TAU_S`` reads the current value
(to change one, set it on :mod:`pmodes.drive.simulation`).
"""

from pmodes.drive import simulation as _simulation
from pmodes.drive.actuators import external_egr, target_phi
from pmodes.drive.air import charge_temperature_k, trapped_air_mass_kg
from pmodes.drive.calibration import calibrate, engine_for
from pmodes.drive.calibration_tables import CalibrationTables, load_calibration_tables
from pmodes.drive.columns import (
    DIESEL_ML_INPUT_COLUMNS,
    DIESEL_OUTPUT_COLUMNS,
    DRIVE_COLUMNS,
    ENGINE_OUTPUT_COLUMNS,
    ML_INPUT_COLUMNS,
    ML_TARGET_COLUMNS,
    SERIES_COLUMNS,
    UNDEFINED_AT_ZERO_POWER_COLUMNS,
    ml_input_columns,
)
from pmodes.drive.fuel_economy import (
    DIESEL_DENSITY_KG_PER_L,
    DIESEL_LHV_J_PER_KG,
    GASOLINE_DENSITY_KG_PER_L,
    GASOLINE_LHV_J_PER_KG,
    KM_PER_MILE,
    LITRES_PER_US_GALLON,
    energy_balance,
    fuel_litres,
)
from pmodes.drive.ftp import FtpResult, simulate_ftp75
from pmodes.drive.maps import EcuMaps
from pmodes.drive.nominal import NOMINAL, Nominal
from pmodes.drive.result import DriveResult
from pmodes.drive.retard_baseline import UniformRetard, uniform_retard_for_no_limit
from pmodes.drive.settings import DriveSettings
from pmodes.drive.simulation import simulate
from pmodes.drive.vehicles import (
    DEFAULT_DIESEL_VEHICLE_ID,
    DEFAULT_VEHICLE_ID,
    default_vehicle,
    drive_vehicle,
    vehicle_fuel,
)
from pmodes.vehicle import ACCESSORY_POWER_TEST_W, DRIVELINE_EFFICIENCY_CURRENT

__all__ = [
    "DriveSettings",
    "DriveResult",
    "simulate",
    "simulate_ftp75",
    "CalibrationTables",
    "load_calibration_tables",
    "UniformRetard",
    "uniform_retard_for_no_limit",
    "FtpResult",
    "default_vehicle",
    "drive_vehicle",
    "DEFAULT_VEHICLE_ID",
    "ML_INPUT_COLUMNS",
    "DIESEL_ML_INPUT_COLUMNS",
    "DEFAULT_DIESEL_VEHICLE_ID",
    "ml_input_columns",
    "ML_TARGET_COLUMNS",
    "SERIES_COLUMNS",
    "energy_balance",
    # also kept from the former single module, and the ECU names
    "UNDEFINED_AT_ZERO_POWER_COLUMNS",
    "ENGINE_OUTPUT_COLUMNS",
    "DIESEL_OUTPUT_COLUMNS",
    "DRIVE_COLUMNS",
    "fuel_litres",
    "vehicle_fuel",
    "NOMINAL",
    "Nominal",
    "EcuMaps",
    "calibrate",
    "engine_for",
    "external_egr",
    "target_phi",
    "charge_temperature_k",
    "trapped_air_mass_kg",
    # constants of the former single module
    "DIESEL_DENSITY_KG_PER_L",
    "DIESEL_LHV_J_PER_KG",
    "GASOLINE_DENSITY_KG_PER_L",
    "GASOLINE_LHV_J_PER_KG",
    "LITRES_PER_US_GALLON",
    "KM_PER_MILE",
    "DRIVELINE_EFFICIENCY_CURRENT",
    "ACCESSORY_POWER_TEST_W",
]

_SIMULATION_CONSTANTS = ("WALL_TAU_S", "RESIDUAL_TAU_S", "TRANSFORM_AIR_ITERATIONS")


def __getattr__(name):
    if name in _SIMULATION_CONSTANTS:  # the value simulate() reads now
        return getattr(_simulation, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

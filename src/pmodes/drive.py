"""Drive-cycle simulation: a speed trace (or dyno trace) -> per-second operating points -> engine cycles.

Pipeline of :func:`simulate` (DESIGN §3.2-3.3)
    1. Engine: the SI preset scaled to the vehicle's displacement and cylinder count
       (:func:`pmodes.ecu.engine_for`); turbocharged rows (``Vehicle.is_turbocharged``, inferred from the
       specific power when the row does not say) get a boost map sized to the rated power.
    2. ECU maps calibrated once per (engine, fuel, turbo, rated power) at nominal conditions
       (:func:`pmodes.ecu.calibrate`, cached in memory and on disk).
    3. Driveline (:func:`pmodes.vehicle.run_driveline`): gear, engine speed and brake-torque demand per
       second, accessory load and driveline efficiency included, with the ECU's full-load curve.
    4. ECU per second: demand -> load -> inlet pressure (throttle / boost) from the *nominal* torque map,
       trapped air (speed-density at the *actual* state), fuel (from the ECU's air estimate: measured manifold
       pressure and temperature, its own valve timing, but nominal humidity; AFR target, no lambda feedback),
       base spark + ``spark_offset_deg``, EGR. At zero or negative demand the throttle closes to the minimum
       inlet pressure and the engine stays fuelled (paper protocol), unless ``decel_fuel_cutoff``.
    5. Transient state carried from second to second by first-order lags (time step 1 s):
       wall temperature T_w -> T_w,ss = 390 K + 45 K u + 25 K N/N_rated with tau = :data:`WALL_TAU_S`
       (30 s; cylinder liner/head metal), starting warm at the preset's 420 K (hot cycles); residual gas
       temperature -> the previous second's exhaust temperature with tau = :data:`RESIDUAL_TAU_S` (1 s).
       With ``state_passes=1`` (default, one batch of engine cycles) that exhaust temperature is the
       nominal map's; ``state_passes=2`` reruns the batch with the simulated exhaust temperatures.
    6. One batched call of the engine core for every second; outputs per second and totals.

Columns
    :data:`ML_INPUT_COLUMNS` are the paper's 10 inputs; :data:`ML_TARGET_COLUMNS` its 5 targets. The ML
    torque target ``torque_nm`` is the **gross indicated torque** (closed cycle plus the gas-exchange
    strokes' share of the cycle integral, before pumping and friction), which stays positive in every
    fuelled second (brake torque is negative in coasting and idle seconds and cannot feed a MAPE).
    ``brake_torque_nm`` is the shaft torque, ``torque_demand_nm`` what the driveline asked for.

Vehicle defaults of the drive model (:func:`drive_vehicle`)
    Where a vehicle row does not give them (``Vehicle.derived_fields``), the vehicle module fills the
    driveline efficiency with FASTSim's conservative constants (automatic 0.92, CVT 0.88, manual 0.94) and the
    accessory load with FASTSim's 700 W. For MY2015-2022 cars on the dynamometer tests the drive model uses
    instead :data:`DRIVELINE_EFFICIENCY_CURRENT` (manual 0.96, automated manual / DCT 0.95, automatic 0.95:
    6-10 speed planetary gearboxes with early converter lock-up; CVT 0.91: belt and pump losses; gearbox and
    final drive together) and :data:`ACCESSORY_POWER_TEST_W` = 400 W (alternator load with A/C and lights
    off: engine management, ignition, injectors, fuel pump, at ~65 % alternator efficiency; coolant and oil
    pumps are part of the engine friction). These are per transmission class, the same for every vehicle,
    and values a row gives (``trans_eff``, ``aux_load_kw``) are kept. They were set after the first EPA
    comparison showed a bias by transmission class (see the EPA report); they belong in
    ``pmodes.vehicle`` and are applied here only because that module is owned elsewhere.

Diesel vehicles
    A vehicle row whose ``fuel`` is ``diesel`` is driven with the diesel engine: the CI preset
    (:data:`pmodes.engine.CI_2L_4CYL_CR`) scaled to the row's displacement and cylinders
    (``ecu.engine_for(..., combustion="ci")``), always turbocharged, burning the n-dodecane surrogate
    (:data:`pmodes.thermo.N_DODECANE`), with the diesel ECU (no throttle: the load is the fuel, boost by the
    inlet-pressure map, injection-timing table; :mod:`pmodes.ecu`). The swept timing is
    ``DriveSettings.injection_offset_deg`` (``spark_offset_deg`` must stay 0); the series carry
    ``injection_timing_deg_btdc`` in place of ``spark_advance_deg_btdc`` (:func:`ml_input_columns`), plus
    soot and the CI combustion outputs (:data:`DIESEL_OUTPUT_COLUMNS`). Fuel volumes are diesel litres at the
    same fuel energy: V = m LHV_liquid,surrogate / LHV_diesel / rho_diesel with :data:`DIESEL_LHV_J_PER_KG` =
    42.8 MJ/kg and :data:`DIESEL_DENSITY_KG_PER_L` = 0.837 kg/L (ultra-low-sulphur diesel, Argonne GREET
    fuel specifications); mpg is miles per US gallon of diesel, as EPA reports diesel vehicles.

Fuel economy
    The engine burns iso-octane (LHV 44.3 MJ/kg). The EPA test fuel is Tier 2 certification gasoline;
    volumes are gasoline litres at the same fuel energy: V = m_iso LHV_iso / LHV_gasoline / rho_gasoline with
    :data:`GASOLINE_LHV_J_PER_KG` = 43.0 MJ/kg and :data:`GASOLINE_DENSITY_KG_PER_L` = 0.745 kg/L; mpg is miles
    per US gallon (3.785411784 L) of that gasoline.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, replace

import numpy as np

from pmodes import ecu
from pmodes.engine import simulate as engine_simulate
from pmodes.engine.api import LIQUID_FUEL_PROPERTIES
from pmodes.thermo.fuel import ISO_OCTANE, N_DODECANE, Fuel
from pmodes.vehicle import (
    SHIFT_MODES,
    DriveCycle,
    DynoTrace,
    Vehicle,
    energy_bookkeeping,
    load_vehicle,
    run_driveline,
)

__all__ = [
    "DriveSettings",
    "DriveResult",
    "simulate",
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
]

#: The paper's 10 ML inputs (units in the names). Two are read as the engine sees them (DESIGN §3.3):
#: "valve timing (internal EGR)" is the total trapped residual fraction ``residual_fraction`` (the swept
#: valve-timing EGR + the ECU's EGR + the clearance-volume gas; the swept level alone is the series column
#: ``internal_egr_fraction``), and "intake air mass" is the trapped air per cylinder and cycle
#: ``intake_air_mass_mg_per_cycle`` (the air *flow* is fuel flow x AFR exactly, so as an input it adds
#: nothing, while the per-cycle mass with the flows fixes the engine speed).
ML_INPUT_COLUMNS = (
    "ambient_temperature_k",
    "relative_humidity",
    "residual_fraction",
    "compression_ratio",
    "spark_advance_deg_btdc",
    "gear_ratio",
    "fuel_flow_g_per_s",
    "air_fuel_ratio",
    "inlet_pressure_pa",
    "intake_air_mass_mg_per_cycle",
)
#: The diesel's 10 ML inputs: the start of injection in place of the spark timing.
DIESEL_ML_INPUT_COLUMNS = tuple("injection_timing_deg_btdc" if c == "spark_advance_deg_btdc" else c
                                for c in ML_INPUT_COLUMNS)
#: The paper's 5 ML targets; ``torque_nm`` is the gross indicated torque (positive whenever fuelled).
ML_TARGET_COLUMNS = ("exhaust_temperature_k", "exhaust_pressure_pa", "no_ppm", "co_ppm", "torque_nm")

#: Engine-core outputs copied into the series (besides the ML targets).
#: Series columns defined only where the brake power is positive (NaN at idle and on the overrun).
UNDEFINED_AT_ZERO_POWER_COLUMNS = ("bsfc_g_per_kwh", "brake_efficiency")

ENGINE_OUTPUT_COLUMNS = (
    "brake_torque_nm", "brake_power_kw", "bsfc_g_per_kwh", "brake_efficiency", "gross_indicated_efficiency",
    "imep_gross_bar", "imep_net_bar", "pmep_bar", "fmep_bar", "bmep_bar", "equivalence_ratio",
    "hc_ppm_c1", "co2_percent", "no_g_per_s", "co_g_per_s", "hc_g_per_s", "co2_g_per_s",
    "peak_pressure_bar", "peak_pressure_angle_deg_atdc", "peak_burned_temperature_k", "peak_mean_temperature_k",
    "evo_temperature_k", "wall_heat_j", "wall_heat_fraction", "ca10_deg_atdc", "ca50_deg_atdc", "ca90_deg_atdc",
    "burn_duration_deg",
)
#: Engine-core outputs added to the series of diesel vehicles (SI series keep their columns: soot is 0 there).
DIESEL_OUTPUT_COLUMNS = ("soot_g_per_s", "ignition_delay_deg", "premixed_fraction", "injection_duration_deg")
DRIVE_COLUMNS = (
    "time_s", "speed_mps", "gear", "rpm", "torque_demand_nm", "load_fraction", "throttle_or_boost_ratio",
    "inlet_temperature_k", "specific_humidity_kg_per_kg", "internal_egr_fraction", "external_egr_fraction",
    "commanded_egr_fraction", "air_flow_g_per_s",
    "wall_temperature_k", "residual_temperature_k", "fuel_cutoff", "torque_limited",
)
SERIES_COLUMNS = DRIVE_COLUMNS + ML_INPUT_COLUMNS + ML_TARGET_COLUMNS + ENGINE_OUTPUT_COLUMNS

#: Default paper-protocol vehicle: 2022 Honda Civic 5-door, 2.0 L naturally aspirated I4, 6-speed manual
#: (EPA test car list row; a C-segment car of 1,474 kg test weight with hot-UDDS and HWFET measurements).
DEFAULT_VEHICLE_ID = "epa22_EN4T1M_c1_7a9e45"
#: Default diesel vehicle: 2016 Audi A3 2.0 TDI (FASTSim row; 2.0 L four-cylinder turbodiesel, 112 kW, 6-speed
#: automated manual), the passenger car of the bundled diesel rows.
DEFAULT_DIESEL_VEHICLE_ID = "fastsim215_db08"
DIESEL_DENSITY_KG_PER_L = 0.837
DIESEL_LHV_J_PER_KG = 42.8e6
DRIVELINE_EFFICIENCY_CURRENT = {"manual": 0.96, "automated_manual": 0.95, "automatic": 0.95, "cvt": 0.91}
ACCESSORY_POWER_TEST_W = 400.0
WALL_TAU_S = 30.0
RESIDUAL_TAU_S = 1.0
#: Fixed-point iterations on the inlet pressure that admits the air for a transformed fuel flow (test-data-2).
TRANSFORM_AIR_ITERATIONS = 4
GASOLINE_DENSITY_KG_PER_L = 0.745
GASOLINE_LHV_J_PER_KG = 43.0e6
LITRES_PER_US_GALLON = 3.785411784
KM_PER_MILE = 1.609344


def _check_range(name, value, lower, upper):
    if not (isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
            and math.isfinite(value) and lower <= value <= upper):
        raise ValueError(f"DriveSettings.{name} = {value!r} is not allowed: expected a number in [{lower}, {upper}]")


@dataclass(frozen=True)
class DriveSettings:
    """Swept and scenario parameters of one drive-cycle run (validated; units in the names).

    Parameters
    ----------
    spark_offset_deg : float
        Added to the ECU's base spark [deg, + = advance], in [-20, 20] (gasoline vehicles; 0 for diesel).
    injection_offset_deg : float
        Added to the diesel ECU's start of injection [deg, + = earlier], in [-20, 20] (diesel vehicles; 0
        for gasoline).
    gear_ratio_scale : float
        Multiplies every gear ratio (engine speed) [-], in [0.5, 2].
    ambient_temperature_k : float
        Ambient air temperature [K], in [230, 330].
    relative_humidity : float
        Ambient relative humidity [-], in [0, 1].
    internal_egr_fraction : float
        Residual (internal EGR) mass fraction at the engine [-], in [0, 0.4] (valve timing).
    compression_ratio : float or None
        Compression ratio (None: the engine's calibrated value), in [6, 22] (spark ignition 6-16 in practice,
        diesel 14-20).
    ambient_pressure_pa : float
        Ambient pressure [Pa], in [50,000, 110,000].
    shift_mode : str
        ``economy``, ``normal`` or ``sport``.
    road_grade_fraction : float
        Road grade, rise over run [-], in [-0.3, 0.3].
    wind_speed_mps : float
        Head wind [m/s], in [-40, 40].
    decel_fuel_cutoff : bool
        Cut fuel while coasting above idle (off in the paper protocol: every second fuelled).
    fuel_flow_scale, rpm_scale : float
        Dataset transforms outside the calibration (the paper's test-data-2: fuel flow x1.2, rpm x0.83), in
        [0.5, 2]. After the driveline and throttle are set, the engine speed is multiplied by ``rpm_scale``
        and the injected fuel per cycle by s = ``fuel_flow_scale / rpm_scale``, so the fuel flow in g/s is
        ``fuel_flow_scale`` times that of the untransformed case: the engine runs at a higher load and a lower
        speed. On a vehicle run the inlet pressure is raised by the same s (throttle opened, or more boost),
        up to the full-load inlet pressure, and the ECU's load, EGR and spark follow it, so the mixture stays at
        the ECU's target except where the inlet pressure is at its limit (richer there). A dyno trace keeps
        its own inlet pressure.
    """

    spark_offset_deg: float = 0.0
    injection_offset_deg: float = 0.0
    gear_ratio_scale: float = 1.0
    # the nominal conditions the ECU is calibrated at (one definition: pmodes.ecu.NOMINAL)
    ambient_temperature_k: float = ecu.NOMINAL.ambient_temperature_k
    relative_humidity: float = ecu.NOMINAL.relative_humidity
    internal_egr_fraction: float = ecu.NOMINAL.internal_egr_fraction
    compression_ratio: float | None = None
    ambient_pressure_pa: float = ecu.NOMINAL.ambient_pressure_pa
    shift_mode: str = "normal"
    road_grade_fraction: float = 0.0
    wind_speed_mps: float = 0.0
    decel_fuel_cutoff: bool = False
    fuel_flow_scale: float = 1.0
    rpm_scale: float = 1.0

    def __post_init__(self):
        _check_range("spark_offset_deg", self.spark_offset_deg, -20.0, 20.0)
        _check_range("injection_offset_deg", self.injection_offset_deg, -20.0, 20.0)
        _check_range("gear_ratio_scale", self.gear_ratio_scale, 0.5, 2.0)
        _check_range("ambient_temperature_k", self.ambient_temperature_k, 230.0, 330.0)
        _check_range("relative_humidity", self.relative_humidity, 0.0, 1.0)
        _check_range("internal_egr_fraction", self.internal_egr_fraction, 0.0, 0.4)
        if self.compression_ratio is not None:
            _check_range("compression_ratio", self.compression_ratio, 6.0, 22.0)
        _check_range("ambient_pressure_pa", self.ambient_pressure_pa, 50.0e3, 110.0e3)
        if self.shift_mode not in SHIFT_MODES:
            raise ValueError(f"DriveSettings.shift_mode = {self.shift_mode!r} is not allowed: expected one of "
                             f"{SHIFT_MODES}")
        _check_range("road_grade_fraction", self.road_grade_fraction, -0.3, 0.3)
        _check_range("wind_speed_mps", self.wind_speed_mps, -40.0, 40.0)
        _check_range("fuel_flow_scale", self.fuel_flow_scale, 0.5, 2.0)
        _check_range("rpm_scale", self.rpm_scale, 0.5, 2.0)
        if not isinstance(self.decel_fuel_cutoff, bool):
            raise ValueError(f"DriveSettings.decel_fuel_cutoff = {self.decel_fuel_cutoff!r} is not allowed: "
                             "expected True or False")
        p_v = self.relative_humidity * float(ecu.saturation_pressure_pa(self.ambient_temperature_k))
        if p_v > 0.1 * self.ambient_pressure_pa:
            raise ValueError(f"DriveSettings.relative_humidity = {self.relative_humidity!r} is not allowed at "
                             f"ambient_temperature_k = {self.ambient_temperature_k!r}: water vapour above 10 % of "
                             "the ambient pressure")


@dataclass(frozen=True, eq=False)
class DriveResult:
    """Result of one run: per-second ``series`` (name -> array) and ``totals`` (name -> float)."""

    series: dict
    totals: dict
    settings: DriveSettings
    vehicle: Vehicle
    cycle_name: str
    maps: ecu.EcuMaps
    driveline: object = None
    cycle: object = None
    extra: dict = field(default_factory=dict)

    def __len__(self):
        return int(self.series["time_s"].size)


def default_vehicle(fuel: str = "gasoline") -> Vehicle:
    """The paper-protocol vehicle (:data:`DEFAULT_VEHICLE_ID`, a 2.0 L NA four-cylinder C-segment car), or
    with ``fuel="diesel"`` the default diesel vehicle (:data:`DEFAULT_DIESEL_VEHICLE_ID`)."""
    if fuel == "diesel":
        return load_vehicle(DEFAULT_DIESEL_VEHICLE_ID)
    if fuel != "gasoline":
        raise ValueError(f"fuel = {fuel!r} is not allowed: expected 'gasoline' or 'diesel'")
    return load_vehicle(DEFAULT_VEHICLE_ID)


def ml_input_columns(combustion: str = "si") -> tuple:
    """The 10 ML input columns of a series: :data:`ML_INPUT_COLUMNS` (SI) or :data:`DIESEL_ML_INPUT_COLUMNS`."""
    return DIESEL_ML_INPUT_COLUMNS if combustion == "ci" else ML_INPUT_COLUMNS


def vehicle_fuel(vehicle: Vehicle) -> Fuel:
    """The engine fuel of a vehicle row: iso-octane (gasoline) or the n-dodecane diesel surrogate."""
    return N_DODECANE if vehicle.fuel == "diesel" else ISO_OCTANE


def drive_vehicle(vehicle: Vehicle) -> Vehicle:
    """The vehicle with the drive model's defaults for derived driveline efficiency and accessory load."""
    changes = {}
    if "driveline_efficiency" in vehicle.derived_fields:
        if vehicle.transmission_kind == "automatic" and vehicle.launch_device == "clutch":
            style = "automated_manual"
        else:
            style = vehicle.transmission_kind
        changes["driveline_efficiency"] = DRIVELINE_EFFICIENCY_CURRENT.get(style, vehicle.driveline_efficiency)
    if "accessory_power_w" in vehicle.derived_fields:
        changes["accessory_power_w"] = ACCESSORY_POWER_TEST_W
    return replace(vehicle, **changes) if changes else vehicle


def _engine_and_maps(vehicle: Vehicle, fuel: Fuel):
    if vehicle.fuel not in ("gasoline", "diesel"):
        raise ValueError(f"vehicle {vehicle.vehicle_id!r}: field 'fuel' = {vehicle.fuel!r}: expected gasoline (SI) "
                         "or diesel (CI)")
    combustion = "ci" if vehicle.fuel == "diesel" else "si"
    engine = ecu.engine_for(vehicle.engine_displacement_l, vehicle.engine_cylinders, vehicle.is_turbocharged,
                            combustion)
    maps = ecu.calibrate(engine, fuel, vehicle.is_turbocharged,
                         vehicle.engine_max_power_kw if vehicle.is_turbocharged else None)
    return engine, maps


def _lag(target, initial, tau_s):
    """First-order lag x_i = x_{i-1} + a (target_{i-1} - x_{i-1}), a = 1 - exp(-1 s / tau); x_0 = initial."""
    a = 1.0 - math.exp(-1.0 / tau_s)
    out = np.empty_like(target)
    x = float(initial)
    for i in range(target.size):
        out[i] = x
        x += a * (target[i] - x)
    return out


def simulate(cycle, vehicle: Vehicle | None = None, settings: DriveSettings | None = None, *,
             fuel: Fuel | None = None, step_deg: float = 1.0, n_slices: int = 4,
             state_passes: int = 1) -> DriveResult:
    """Simulate a drive cycle (or an engine dyno trace) second by second.

    Parameters
    ----------
    cycle : DriveCycle or DynoTrace
        Speed trace (vehicle run: D + 1 samples give D one-second points) or dyno trace (engine-only run, one
        point per sample: rpm and fuel flow given; the air from ``air_fuel_ratio`` when given, the inlet
        pressure from ``inlet_pressure_pa`` when given, else from inverting the ECU's nominal fuel map).
    vehicle : Vehicle, optional
        Default :func:`default_vehicle`.
    settings : DriveSettings, optional
        Default ``DriveSettings()`` (nominal conditions).
    fuel : Fuel, optional
        Fuel of the engine; default :func:`vehicle_fuel` (iso-octane for gasoline rows, n-dodecane for diesel
        rows, which are driven with the diesel engine).
    step_deg : float
        Crank-angle step of the engine core [deg].
    n_slices : int
        Burned-gas elements of the engine core (NO resolution).
    state_passes : int
        1: residual temperature from the nominal map's exhaust temperature; 2: rerun with the simulated one.

    Returns
    -------
    DriveResult
        ``series``: one entry per one-second interval (:data:`SERIES_COLUMNS`); ``totals``: distance_km,
        fuel_kg, fuel_l_per_100km, mpg, co2/no/co/hc g per km and more. Deterministic.
    """
    vehicle = drive_vehicle(default_vehicle() if vehicle is None else vehicle)
    settings = DriveSettings() if settings is None else settings
    if not isinstance(settings, DriveSettings):
        raise TypeError(f"settings must be a DriveSettings, got {type(settings).__name__}")
    if state_passes not in (1, 2):
        raise ValueError(f"state_passes = {state_passes!r} is not allowed: expected 1 or 2")
    fuel = vehicle_fuel(vehicle) if fuel is None else fuel
    engine, maps = _engine_and_maps(vehicle, fuel)
    ci = engine.combustion == "ci"
    if ci and settings.spark_offset_deg != 0.0:
        raise ValueError(f"DriveSettings.spark_offset_deg = {settings.spark_offset_deg!r} is not allowed for the "
                         f"diesel vehicle {vehicle.vehicle_id!r}: use injection_offset_deg")
    if not ci and settings.injection_offset_deg != 0.0:
        raise ValueError(f"DriveSettings.injection_offset_deg = {settings.injection_offset_deg!r} is not allowed "
                         f"for the gasoline vehicle {vehicle.vehicle_id!r}: use spark_offset_deg")
    p_amb = settings.ambient_pressure_pa
    amb_scale = p_amb / ecu.NOMINAL.ambient_pressure_pa
    afr_s = fuel.stoichiometric_afr()
    driveline = None

    if isinstance(cycle, DynoTrace):
        n = len(cycle)  # every dyno sample is one operating point
        time_s = np.asarray(cycle.time_s[:n], dtype=float)
        rpm = np.asarray(cycle.engine_speed_rpm[:n], dtype=float)
        fuel_flow_cmd = np.asarray(cycle.fuel_flow_g_per_s[:n], dtype=float)
        speed = np.zeros(n)
        gear = np.zeros(n, dtype=np.int64)
        gear_ratio = np.zeros(n)
        demand = np.full(n, np.nan)
        cutoff = fuel_flow_cmd <= 0.0
        limited = np.zeros(n, dtype=bool)
        if np.any(rpm <= 0.0):
            k = int(np.flatnonzero(rpm <= 0.0)[0])
            raise ValueError(f"{cycle.source or cycle.name}: field 'rpm', row {k + 1}: value {rpm[k]!r}: an "
                             "engine-only run needs rpm > 0")
        cycles_per_s = rpm * engine.n_cylinders / 120.0
        fuel_cyc = fuel_flow_cmd * 1e-3 / cycles_per_s
        if cycle.inlet_pressure_pa is not None:
            p_in = np.asarray(cycle.inlet_pressure_pa[:n], dtype=float)
            load = maps.load_for_inlet_pressure(rpm, p_in)
        else:
            # invert the nominal fuel map along the load axis at each speed
            j, w = maps._row_weights(rpm)
            rows = maps._rows(maps.fuel_flow_g_per_s, j, w)
            k = np.clip((rows < fuel_flow_cmd[:, None]).sum(axis=1) - 1, 0, maps.load_grid.size - 2)
            idx = np.arange(n)
            f0, f1 = rows[idx, k], rows[idx, k + 1]
            load = np.clip(maps.load_grid[k] + (fuel_flow_cmd - f0) / (f1 - f0) * np.diff(maps.load_grid)[k], 0, 1)
            p_in = maps.inlet_pressure_for_load(rpm, load, p_amb)
    else:
        if not isinstance(cycle, DriveCycle):
            raise TypeError(f"cycle must be a DriveCycle or DynoTrace, got {type(cycle).__name__}")

        def full_load(r):
            # at altitude the full-load torque falls about with the available inlet pressure
            return maps.full_load_torque_nm(r) * amb_scale

        driveline = run_driveline(cycle, vehicle, settings.shift_mode,
                                  road_grade_fraction=settings.road_grade_fraction,
                                  wind_speed_mps=settings.wind_speed_mps,
                                  gear_ratio_scale=settings.gear_ratio_scale, max_engine_torque_nm=full_load,
                                  decel_fuel_cutoff=settings.decel_fuel_cutoff)
        n = len(driveline)
        time_s = driveline.time_s
        speed = driveline.speed_mps
        gear = driveline.gear
        gear_ratio = driveline.total_ratio
        rpm = driveline.engine_speed_rpm
        demand = driveline.engine_torque_demand_nm
        cutoff = driveline.fuel_cutoff.copy()
        limited = driveline.torque_limited.copy()
        load_des = maps.load_for_torque(rpm, demand)
        p_des = maps.lookup("inlet_pressure_pa", rpm, load_des)
        p_max = maps.max_inlet_pressure(rpm) * amb_scale
        if ci:
            # unthrottled: the load is the fuel; the boost follows the load, limited by the ambient pressure
            load = np.where(cutoff, 0.0, load_des)
            p_in = np.minimum(maps.lookup("inlet_pressure_pa", rpm, load) * amb_scale, p_max)
        else:
            p_in = np.clip(p_des, np.minimum(ecu.MIN_INLET_PRESSURE_PA, p_max), p_max)
            p_in = np.where(cutoff, np.minimum(ecu.MIN_INLET_PRESSURE_PA, p_max), p_in)
            load = maps.load_for_inlet_pressure(rpm, p_in)
        fuel_flow_cmd = None

    rpm = rpm * settings.rpm_scale  # dataset transform (test-data-2); 1 in the paper protocol

    # ---- ECU actuators and the actual charge
    nom = ecu.NOMINAL
    turbo = maps.turbocharged
    egr = ecu.external_egr(load, settings.internal_egr_fraction, engine.combustion)
    residual = np.full(n, settings.internal_egr_fraction) + egr
    t_in = ecu.charge_temperature_k(settings.ambient_temperature_k, p_in, p_amb, turbo)
    x_v = float(ecu.water_mole_fraction(settings.ambient_temperature_k, settings.relative_humidity, p_amb))
    omega = float(ecu.specific_humidity_kg_per_kg(settings.ambient_temperature_k, settings.relative_humidity, p_amb))
    air_cyc = ecu.trapped_air_mass_kg(engine, p_in, t_in, x_v, residual)
    if fuel_flow_cmd is None:
        x_v_nom = float(ecu.water_mole_fraction(nom.ambient_temperature_k, nom.relative_humidity,
                                                nom.ambient_pressure_pa))
        # the ECU's air model: measured MAP and MAT, the residual it commands, the nominal humidity
        air_ecu = ecu.trapped_air_mass_kg(engine, p_in, t_in, x_v_nom, residual)
        phi_target = maps.lookup("phi", rpm, load)
        fuel_cyc = np.where(cutoff, 0.0, phi_target * air_ecu / afr_s)
    elif isinstance(cycle, DynoTrace) and cycle.air_fuel_ratio is not None:
        afr = np.asarray(cycle.air_fuel_ratio[:n], dtype=float)
        air_cyc = np.where(fuel_cyc > 0.0, fuel_cyc * afr, air_cyc)
    scale = settings.fuel_flow_scale / settings.rpm_scale
    fuel_cyc = fuel_cyc * scale  # fuel flow in g/s x fuel_flow_scale
    if scale != 1.0 and fuel_flow_cmd is None:
        # dataset transform on a vehicle run: the throttle (or the boost) admits the air for the extra fuel per
        # cycle, up to full load; the ECU then reads the new manifold pressure (load, EGR, spark, below).
        # Only where the inlet pressure is at its limit does the mixture get richer than the ECU's target.
        # Fixed-point iteration on the inlet pressure (trapped air is nearly proportional to it).
        p_cap = maps.max_inlet_pressure(rpm) * amb_scale
        p_in = np.minimum(p_in * scale, p_cap)
        for iteration in range(TRANSFORM_AIR_ITERATIONS + 1):  # the last pass only sets the final charge
            if not ci:
                load = maps.load_for_inlet_pressure(rpm, p_in)
                egr = ecu.external_egr(load, settings.internal_egr_fraction, engine.combustion)
                residual = np.full(n, settings.internal_egr_fraction) + egr
            t_in = ecu.charge_temperature_k(settings.ambient_temperature_k, p_in, p_amb, turbo)
            air_cyc = ecu.trapped_air_mass_kg(engine, p_in, t_in, x_v, residual)
            if iteration < TRANSFORM_AIR_ITERATIONS:
                air_target = fuel_cyc * afr_s / maps.lookup("phi", rpm, load)
                p_in = np.where(fuel_cyc > 0.0, np.minimum(p_in * air_target / air_cyc, p_cap), p_in)
    if ci:
        timing_name = "injection_timing_deg_btdc"
        low, high = ecu.CI_TIMING_LIMITS_DEG
        spark = np.clip(maps.lookup("spark_advance_deg_btdc", rpm, load) + settings.injection_offset_deg,
                        low - 10.0, high + 15.0)
    else:
        timing_name = "spark_advance_deg_btdc"
        spark = np.clip(maps.lookup("spark_advance_deg_btdc", rpm, load) + settings.spark_offset_deg, -30.0, 70.0)
    compression_ratio = engine.compression_ratio if settings.compression_ratio is None else settings.compression_ratio

    # ---- state carried from second to second
    t_wall_ss = 390.0 + 45.0 * load + 25.0 * rpm / engine.rated_speed_rpm
    t_wall = _lag(t_wall_ss, engine.wall_temperature_k, WALL_TAU_S)
    t_exh_guess = maps.lookup("exhaust_temperature_k", rpm, load)
    t_res = np.clip(_lag(t_exh_guess, t_exh_guess[0], RESIDUAL_TAU_S), 400.0, 1500.0)

    def run(t_residual):
        return engine_simulate(rpm, air_cyc, fuel_cyc, specific_humidity_kg_per_kg=omega,
                               internal_egr_fraction=residual, inlet_pressure_pa=p_in, inlet_temperature_k=t_in,
                               **{timing_name: spark}, compression_ratio=compression_ratio,
                               wall_temperature_k=t_wall, residual_temperature_k=t_residual,
                               ambient_pressure_pa=p_amb, engine=engine, fuel=fuel, step_deg=step_deg,
                               n_slices=n_slices)

    out = run(t_res)
    if state_passes == 2:
        t_exh = out["exhaust_temperature_k"]
        t_res = np.clip(_lag(t_exh, t_exh[0], RESIDUAL_TAU_S), 400.0, 1500.0)
        out = run(t_res)

    fuel_flow = out["fuel_flow_g_per_s"]
    air_flow = out["air_flow_g_per_s"]
    with np.errstate(divide="ignore", invalid="ignore"):
        afr_actual = np.where(fuel_flow > 0.0, air_flow / fuel_flow, np.nan)
    series = {
        "time_s": np.asarray(time_s, dtype=float),
        "speed_mps": np.asarray(speed, dtype=float),
        "gear": np.asarray(gear, dtype=np.int64),
        "rpm": np.asarray(rpm, dtype=float),
        "torque_demand_nm": np.asarray(demand, dtype=float),
        "load_fraction": load,
        "throttle_or_boost_ratio": p_in / p_amb,
        "inlet_temperature_k": t_in,
        "specific_humidity_kg_per_kg": np.full(n, omega),
        "external_egr_fraction": egr,
        "commanded_egr_fraction": residual,  # swept internal EGR + ECU EGR, the engine's internal_egr_fraction
        "residual_fraction": out["residual_fraction"],  # total trapped residual incl. the clearance-volume gas
        "wall_temperature_k": t_wall,
        "residual_temperature_k": t_res,
        "fuel_cutoff": np.asarray(cutoff, dtype=bool),
        "torque_limited": np.asarray(limited, dtype=bool),
        # the 10 ML inputs
        "ambient_temperature_k": np.full(n, float(settings.ambient_temperature_k)),
        "relative_humidity": np.full(n, float(settings.relative_humidity)),
        "internal_egr_fraction": np.full(n, float(settings.internal_egr_fraction)),
        "compression_ratio": np.full(n, float(compression_ratio)),
        timing_name: spark,
        "gear_ratio": np.asarray(gear_ratio, dtype=float),
        "fuel_flow_g_per_s": fuel_flow,
        "air_fuel_ratio": afr_actual,
        "inlet_pressure_pa": p_in,
        "intake_air_mass_mg_per_cycle": air_cyc * 1e6,
        "air_flow_g_per_s": air_flow,
        # the 5 ML targets
        "exhaust_temperature_k": out["exhaust_temperature_k"],
        "exhaust_pressure_pa": out["exhaust_pressure_pa"],
        "no_ppm": out["no_ppm"],
        "co_ppm": out["co_ppm"],
        "torque_nm": out["gross_indicated_torque_nm"],
    }
    for name in ENGINE_OUTPUT_COLUMNS + (DIESEL_OUTPUT_COLUMNS if ci else ()):
        series[name] = out[name]
    totals = _totals(series, cycle, driveline, fuel, ci)
    return DriveResult(series=series, totals=totals, settings=settings, vehicle=vehicle,
                       cycle_name=getattr(cycle, "name", ""), maps=maps, driveline=driveline, cycle=cycle)


def fuel_litres(fuel_kg: float, fuel: Fuel, ci: bool = False) -> float:
    """Litres of the test fuel at the same fuel energy (module docstring: gasoline, or diesel for CI)."""
    if ci:
        latent = LIQUID_FUEL_PROPERTIES.get(fuel.name, (0.0, 0.0))[1]
        return fuel_kg * (fuel.lhv_J_per_kg - latent) / DIESEL_LHV_J_PER_KG / DIESEL_DENSITY_KG_PER_L
    return fuel_kg * fuel.lhv_J_per_kg / GASOLINE_LHV_J_PER_KG / GASOLINE_DENSITY_KG_PER_L


def _totals(series, cycle, driveline, fuel: Fuel, ci: bool = False) -> dict:
    dt = 1.0
    fuel_kg = float(np.sum(series["fuel_flow_g_per_s"]) * dt * 1e-3)
    distance_km = cycle.distance_km if isinstance(cycle, DriveCycle) else 0.0
    litres = fuel_litres(fuel_kg, fuel, ci)
    omega = series["rpm"] * math.pi / 30.0
    brake_j = float(np.sum(np.maximum(series["brake_torque_nm"], 0.0) * omega) * dt)
    totals = {
        "duration_s": float(series["time_s"].size * dt),
        "distance_km": float(distance_km),
        "fuel_kg": fuel_kg,
        "fuel_l": litres,
        "fuel_l_per_100km": 100.0 * litres / distance_km if distance_km > 0 else math.nan,
        "mpg": (distance_km / KM_PER_MILE) / (litres / LITRES_PER_US_GALLON) if litres > 0 and distance_km > 0
        else math.nan,
        "fuel_energy_mj": fuel_kg * fuel.lhv_J_per_kg * 1e-6,
        "brake_energy_mj": brake_j * 1e-6,
        "mean_brake_efficiency": brake_j / (fuel_kg * fuel.lhv_J_per_kg) if fuel_kg > 0 else math.nan,
        "torque_limited_s": float(np.sum(series["torque_limited"])),
        "fuel_cutoff_s": float(np.sum(series["fuel_cutoff"])),
        "n_shifts": float(np.sum(np.diff(series["gear"][series["gear"] > 0]) != 0)) if series["gear"].size else 0.0,
    }
    for species in ("co2", "no", "co", "hc", "soot"):
        column = f"{species}_g_per_s"
        grams = float(np.sum(series[column]) * dt) if column in series else 0.0  # SI series carry no soot
        totals[f"{species}_g"] = grams
        totals[f"{species}_g_per_km"] = grams / distance_km if distance_km > 0 else math.nan
    for name in ML_TARGET_COLUMNS:
        totals[f"mean_{name}"] = float(np.mean(series[name]))
    return totals


def energy_balance(result: DriveResult):
    """Vehicle-side energy bookkeeping of a drive result (:func:`pmodes.vehicle.energy_bookkeeping`)."""
    if result.driveline is None:
        raise ValueError("energy_balance needs a vehicle run (a DriveCycle), not a dyno trace")
    s = result.settings
    return energy_bookkeeping(result.cycle, result.vehicle, result.driveline, s.road_grade_fraction,
                              s.wind_speed_mps)

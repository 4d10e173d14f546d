"""The columns of a drive run's per-second series (a stored data format: names and order stay fixed).

ML columns
    :data:`ML_INPUT_COLUMNS` are the paper's 10 inputs; :data:`ML_TARGET_COLUMNS` its 5 targets. The ML
    torque target ``torque_nm`` is the **gross indicated torque** (closed cycle plus the gas-exchange
    strokes' share of the cycle integral, before pumping and friction), which stays positive in every
    fuelled second (brake torque is negative in coasting and idle seconds and cannot feed a MAPE).
    ``brake_torque_nm`` is the shaft torque, ``torque_demand_nm`` what the driveline asked for. Diesel
    series carry ``injection_timing_deg_btdc`` in place of ``spark_advance_deg_btdc``
    (:data:`DIESEL_ML_INPUT_COLUMNS`, :func:`ml_input_columns`).
Dilution
    Three columns, three quantities: ``internal_egr_fraction`` is the swept internal EGR (valve timing,
    ``DriveSettings.internal_egr_fraction``), ``external_egr_fraction`` the ECU's EGR map (plus the calibration
    table's, if any), and ``commanded_egr_fraction`` their sum, the dilution the engine core is commanded. The ML input
    ``residual_fraction`` is the total trapped residual the engine core reports (the commanded dilution plus
    the clearance-volume gas).
"""

from __future__ import annotations

__all__ = [
    "ML_INPUT_COLUMNS",
    "DIESEL_ML_INPUT_COLUMNS",
    "ML_TARGET_COLUMNS",
    "UNDEFINED_AT_ZERO_POWER_COLUMNS",
    "ENGINE_OUTPUT_COLUMNS",
    "DIESEL_OUTPUT_COLUMNS",
    "DRIVE_COLUMNS",
    "SERIES_COLUMNS",
    "ml_input_columns",
]

#: The paper's 10 ML inputs (units in the names). Two are read as the engine sees them (docs/design.md §3.3):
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

#: Series columns defined only where the brake power is positive (NaN at idle and on the overrun).
UNDEFINED_AT_ZERO_POWER_COLUMNS = ("bsfc_g_per_kwh", "brake_efficiency")

#: Engine-core outputs copied into the series (besides the ML targets). The last two are the combustion
#: stability of docs/physics.md §6: x_b at EVO (< 1: a partial burn) and the flag ``unstable_combustion`` (1.0
#: where the engine core's COV of IMEP exceeds 5 % or less than 90 % has burned at EVO, else 0.0). The COV itself,
#: ``cov_imep_percent``, stays an engine-core output: it is NaN for the diesel, and stored series are finite.
ENGINE_OUTPUT_COLUMNS = (
    "brake_torque_nm", "brake_power_kw", "bsfc_g_per_kwh", "brake_efficiency", "gross_indicated_efficiency",
    "imep_gross_bar", "imep_net_bar", "pmep_bar", "fmep_bar", "bmep_bar", "equivalence_ratio",
    "hc_ppm_c1", "co2_percent", "no_g_per_s", "co_g_per_s", "hc_g_per_s", "co2_g_per_s",
    "peak_pressure_bar", "peak_pressure_angle_deg_atdc", "peak_burned_temperature_k", "peak_mean_temperature_k",
    "evo_temperature_k", "wall_heat_j", "wall_heat_fraction", "ca10_deg_atdc", "ca50_deg_atdc", "ca90_deg_atdc",
    "burn_duration_deg", "evo_burned_fraction", "unstable_combustion",
)
#: Engine-core outputs added to the series of diesel vehicles (SI series keep their columns: soot is 0 there).
DIESEL_OUTPUT_COLUMNS = ("soot_g_per_s", "ignition_delay_deg", "premixed_fraction", "injection_duration_deg")
#: The drive model's own columns (vehicle, ECU and the carried state).
DRIVE_COLUMNS = (
    "time_s", "speed_mps", "gear", "rpm", "torque_demand_nm", "load_fraction", "throttle_or_boost_ratio",
    "inlet_temperature_k", "specific_humidity_kg_per_kg", "internal_egr_fraction", "external_egr_fraction",
    "commanded_egr_fraction", "air_flow_g_per_s",
    "wall_temperature_k", "residual_temperature_k", "fuel_cutoff", "torque_limited",
    "coolant_temperature_k", "lambda_fuel_trim", "idle_air_factor",
)
SERIES_COLUMNS = DRIVE_COLUMNS + ML_INPUT_COLUMNS + ML_TARGET_COLUMNS + ENGINE_OUTPUT_COLUMNS


def ml_input_columns(combustion: str = "si") -> tuple:
    """The 10 ML input columns of a series: :data:`ML_INPUT_COLUMNS` (SI) or :data:`DIESEL_ML_INPUT_COLUMNS`."""
    return DIESEL_ML_INPUT_COLUMNS if combustion == "ci" else ML_INPUT_COLUMNS

"""Stand-in case simulators for the campaign tests: fast substitutes for ``pmodes.drive`` (``simulate_case``).

Both have the signature of :func:`pmodes.campaign.simulate_case` and are deterministic functions of the case.
They are real physics on a reduced scope, not random numbers, and live here, never in ``src``:

``driveline_standin``
    The commute through the real road-load and driveline models (``pmodes.vehicle.run_driveline``, whose
    small numba kernel compiles in a few seconds per process) for every second, with fuel flow from a
    Willans line whose indicated efficiency follows the Otto cycle at the case's compression ratio, spark
    offset and EGR. A few ms per 1,500-point case, so subprocess tests (CLI, MPI, SIGKILL) stay short.
``engine_standin``
    The same driveline, then the real engine kernel (``pmodes.engine.simulate``, numba) on ``ENGINE_POINTS``
    seconds spread over the commute. Tens of ms per case after a ~20 s compilation per process.

Test hooks (read at call time, so they reach spawned workers and subprocesses through the environment):
``PMODES_STANDIN_SLEEP_S`` sleeps that long per case (to kill a run in the middle);
``PMODES_STANDIN_FAIL_IDS`` (comma-separated case ids) makes ``failing_standin`` raise for them;
``PMODES_STANDIN_WARM_LOG`` appends ``pid`` to that file on every warm-up call (duration_s <= 3).
"""

from __future__ import annotations

import functools
import os
import time

import numpy as np

from pmodes.campaign.cases import commute_cycle

ENGINE_POINTS = int(os.environ.get("PMODES_STANDIN_ENGINE_POINTS", "12"))  # benchmarks raise it
LHV_J_PER_KG = 43.0e6
GAMMA = 1.3


@functools.lru_cache(maxsize=1)
def _vehicle():
    from pmodes.vehicle import load_vehicles

    return load_vehicles("gasoline")[0]


def _hooks(case, options):
    log = os.environ.get("PMODES_STANDIN_WARM_LOG")
    if log and options.duration_s is not None and options.duration_s <= 3:
        with open(log, "a") as f:
            f.write(f"{os.getpid()}\n")
    sleep = float(os.environ.get("PMODES_STANDIN_SLEEP_S", "0") or 0)
    if sleep and (options.duration_s is None or options.duration_s > 3):
        time.sleep(sleep)


def _driveline(case, options):
    from pmodes.vehicle import run_driveline

    cycle = commute_cycle(case.commute, options.duration_s)
    trace = run_driveline(cycle, _vehicle(), gear_ratio_scale=case.gear_ratio_scale)
    return trace


def _saturation_pressure_pa(temperature_k):
    t_c = np.asarray(temperature_k) - 273.15
    return 611.21 * np.exp((18.678 - t_c / 234.5) * (t_c / (257.14 + t_c)))  # Buck (1981)


def _specific_humidity(case, pressure_pa=101325.0):
    p_v = case.relative_humidity * _saturation_pressure_pa(case.ambient_temperature_k)
    return float(0.622 * p_v / (pressure_pa - p_v))


def driveline_standin(case, options):
    """Road load + driveline for every second, Willans-line fuel flow (see the module docstring)."""
    _hooks(case, options)
    trace = _driveline(case, options)
    rpm = trace.engine_speed_rpm * case.rpm_scale
    omega = rpm * np.pi / 30.0
    brake_w = np.maximum(trace.engine_torque_demand_nm, 0.0) * omega
    displacement_m3 = 2.0e-3
    fmep_pa = 0.97e5 + 0.15e5 * (rpm / 1000.0) + 0.05e5 * (rpm / 1000.0) ** 2  # Heywood-style friction
    friction_w = fmep_pa * displacement_m3 * rpm / 120.0
    otto = 1.0 - case.compression_ratio ** (1.0 - GAMMA)
    eta_indicated = 0.75 * otto * (1.0 - 0.002 * case.spark_offset_deg ** 2 / 10.0) * (1.0 - 0.3 * case.internal_egr_fraction)
    fuel_g_per_s = (brake_w + friction_w) / (eta_indicated * LHV_J_PER_KG) * 1e3 * case.fuel_flow_scale
    n = rpm.size
    return {
        "time_s": np.asarray(trace.time_s, dtype=np.float64),
        "vehicle_speed_mps": np.asarray(trace.speed_mps, dtype=np.float64),
        "gear": np.asarray(trace.gear, dtype=np.int64),
        "engine_speed_rpm": rpm,
        "engine_torque_nm": np.asarray(trace.engine_torque_demand_nm, dtype=np.float64),
        "fuel_flow_g_per_s": fuel_g_per_s,
        "ambient_temperature_k": np.full(n, case.ambient_temperature_k),
        "specific_humidity_kg_per_kg": np.full(n, _specific_humidity(case)),
        "internal_egr_fraction": np.full(n, case.internal_egr_fraction),
        "compression_ratio": np.full(n, case.compression_ratio),
        "spark_offset_deg": np.full(n, case.spark_offset_deg),
    }


def failing_standin(case, options):
    """``driveline_standin`` that raises for the case ids in ``PMODES_STANDIN_FAIL_IDS``."""
    fail = {int(i) for i in os.environ.get("PMODES_STANDIN_FAIL_IDS", "").split(",") if i.strip()}
    if case.case_id in fail and options.duration_s is None:
        raise RuntimeError(f"stand-in failure injected for case {case.case_id}")
    return driveline_standin(case, options)


def engine_standin(case, options):
    """Driveline, then ``pmodes.engine.simulate`` on ENGINE_POINTS seconds of the commute."""
    from pmodes.engine import SI_2L_4CYL_PFI, air_mass_for_inlet_pressure, simulate
    from pmodes.thermo.fuel import ISO_OCTANE

    _hooks(case, options)
    trace = _driveline(case, options)
    n_points = min(ENGINE_POINTS, trace.time_s.size)
    pick = np.linspace(0, trace.time_s.size - 1, n_points).round().astype(np.int64)
    rpm = np.maximum(trace.engine_speed_rpm[pick] * case.rpm_scale, 600.0)
    load = np.clip(trace.engine_torque_demand_nm[pick] / np.maximum(trace.max_engine_torque_nm[pick], 1.0), 0.05, 1.0)
    inlet_pa = 30.0e3 + 65.0e3 * load
    air_kg = air_mass_for_inlet_pressure(SI_2L_4CYL_PFI, inlet_pa, case.ambient_temperature_k)
    fuel_kg = air_kg / ISO_OCTANE.stoichiometric_afr() * case.fuel_flow_scale
    out = simulate(rpm, air_kg, fuel_kg, specific_humidity_kg_per_kg=_specific_humidity(case),
                   internal_egr_fraction=case.internal_egr_fraction, inlet_pressure_pa=inlet_pa,
                   inlet_temperature_k=case.ambient_temperature_k, spark_advance_deg_btdc=20.0 + case.spark_offset_deg,
                   compression_ratio=case.compression_ratio, step_deg=2.0, n_slices=2)
    columns = {"time_s": np.asarray(trace.time_s[pick], dtype=np.float64), "engine_speed_rpm": rpm,
               "inlet_pressure_pa": inlet_pa, "air_mass_kg": np.asarray(air_kg, dtype=np.float64)}
    for name in ("fuel_flow_g_per_s", "exhaust_temperature_k", "exhaust_pressure_pa", "no_ppm", "co_ppm",
                 "brake_torque_nm", "imep_gross_bar"):
        columns[name] = out[name]
    return columns

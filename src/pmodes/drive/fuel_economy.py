"""Fuel economy and totals of a drive run: fuel volumes, L/100 km, mpg, emissions per km, energy balance.

Gasoline
    The engine burns iso-octane (LHV 44.3 MJ/kg). The EPA test fuel is Tier 2 certification gasoline;
    volumes are gasoline litres at the same fuel energy: V = m_iso LHV_iso / LHV_gasoline / rho_gasoline with
    :data:`GASOLINE_LHV_J_PER_KG` = 43.0 MJ/kg and :data:`GASOLINE_DENSITY_KG_PER_L` = 0.745 kg/L; mpg is miles
    per US gallon (3.785411784 L) of that gasoline.
Diesel
    The diesel engine burns the n-dodecane surrogate; volumes are diesel litres at the same fuel energy:
    V = m LHV_liquid,surrogate / LHV_diesel / rho_diesel (LHV_liquid: the surrogate's LHV less its latent
    heat, :data:`pmodes.engine.api.LIQUID_FUEL_PROPERTIES`) with :data:`DIESEL_LHV_J_PER_KG` = 42.8 MJ/kg and
    :data:`DIESEL_DENSITY_KG_PER_L` = 0.837 kg/L (ultra-low-sulphur diesel, Argonne GREET fuel
    specifications); mpg is miles per US gallon of diesel, as EPA reports diesel vehicles.
Totals (:func:`drive_totals`)
    Sums over the one-second points (time step 1 s): fuel, brake energy (positive brake power only),
    emissions in g and g/km (``nan`` per km on a dyno trace, which has no distance), seconds torque-limited
    or fuel-cut, gear shifts, and the mean of each ML target.
"""

from __future__ import annotations

import math

import numpy as np

from pmodes.drive.columns import ML_TARGET_COLUMNS
from pmodes.engine.api import LIQUID_FUEL_PROPERTIES
from pmodes.thermo.fuel import Fuel
from pmodes.vehicle import DriveCycle, energy_bookkeeping

__all__ = ["fuel_litres", "drive_totals", "energy_balance"]

DIESEL_DENSITY_KG_PER_L = 0.837
DIESEL_LHV_J_PER_KG = 42.8e6
GASOLINE_DENSITY_KG_PER_L = 0.745
GASOLINE_LHV_J_PER_KG = 43.0e6
LITRES_PER_US_GALLON = 3.785411784
KM_PER_MILE = 1.609344


def fuel_litres(fuel_kg: float, fuel: Fuel, ci: bool = False) -> float:
    """Litres of the test fuel at the same fuel energy (module docstring: gasoline, or diesel for CI)."""
    if ci:
        latent = LIQUID_FUEL_PROPERTIES.get(fuel.name, (0.0, 0.0))[1]
        return fuel_kg * (fuel.lhv_J_per_kg - latent) / DIESEL_LHV_J_PER_KG / DIESEL_DENSITY_KG_PER_L
    return fuel_kg * fuel.lhv_J_per_kg / GASOLINE_LHV_J_PER_KG / GASOLINE_DENSITY_KG_PER_L


def drive_totals(series: dict, cycle, fuel: Fuel, ci: bool = False) -> dict:
    """Totals of a run's per-second ``series`` (module docstring); distances from ``cycle`` (a DriveCycle,
    or a dyno trace without distance)."""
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


def energy_balance(result):
    """Vehicle-side energy bookkeeping of a drive result (:func:`pmodes.vehicle.energy_bookkeeping`)."""
    if result.driveline is None:
        raise ValueError("energy_balance needs a vehicle run (a DriveCycle), not a dyno trace")
    s = result.settings
    return energy_bookkeeping(result.cycle, result.vehicle, result.driveline, s.road_grade_fraction,
                              s.wind_speed_mps)

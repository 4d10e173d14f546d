"""Moist air: water saturation pressure, water mole fraction and specific humidity (docs/physics.md §2).

The ambient air of a drive cycle is given by its temperature, relative humidity RH and pressure p. The
water vapour partial pressure is p_v = RH p_sat(T) with the Magnus form of p_sat (Alduchov & Eskridge
1996); the water mole fraction of the moist air is x_v = p_v / p and its specific humidity (water per dry
air) omega = 0.622 p_v / (p - p_v). The functions take scalars or arrays and return arrays (NumPy).
"""

from __future__ import annotations

import numpy as np

__all__ = ["saturation_pressure_pa", "water_mole_fraction", "specific_humidity_kg_per_kg"]


def saturation_pressure_pa(temperature_k):
    """Water saturation pressure [Pa], Magnus form (Alduchov & Eskridge 1996; docs/physics.md §2)."""
    t_c = np.asarray(temperature_k, dtype=float) - 273.15
    return 610.94 * np.exp(17.625 * t_c / (t_c + 243.04))


def water_mole_fraction(temperature_k, relative_humidity, pressure_pa):
    """x_H2O = RH p_sat(T) / p [-]."""
    return np.asarray(relative_humidity, dtype=float) * saturation_pressure_pa(temperature_k) / np.asarray(
        pressure_pa, dtype=float)


def specific_humidity_kg_per_kg(temperature_k, relative_humidity, pressure_pa):
    """omega = 0.622 p_v / (p - p_v) [kg water / kg dry air] (docs/physics.md §2)."""
    p_v = np.asarray(relative_humidity, dtype=float) * saturation_pressure_pa(temperature_k)
    return 0.622 * p_v / (np.asarray(pressure_pa, dtype=float) - p_v)

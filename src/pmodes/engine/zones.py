"""The unburned and burned zones of the burning charge (docs/physics.md §5a).

- Unburned end gas: compressed isentropically with its real c_p from the spark-time mean state (midpoint rule
  in ln T: T_u,new = T_u (p_new/p)^(R/c_p(T_u))).
- Burned zone: its temperature follows from the volume constraint P V = R [N_u (1 - x_b) T_u + N_b x_b T_b] once
  more than MIN_BURNED_FRACTION_FOR_RECOVERY has burned; the first gas follows an isentrope.
- Its composition: at ignition the adiabatic-flame products of the whole charge (SI) or the lean products of the
  whole charge, i.e. the residual-gas composition (CI: no dissociation at the mean burned-zone temperature of a
  lean diesel); the SI zone then follows the mean of its elements
  (:func:`pmodes.engine.elements.mean_burned_composition`). Its moles hold the charge's atoms.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from pmodes.engine.composition import reactant_enthalpy_over_r, total_moles_from_fractions
from pmodes.engine.flame import flame_temperature
from pmodes.engine.mixture import (
    COL_T_MID,
    N_PRODUCTS,
    accumulate_product_coefficients,
    coefficient_tuple,
    poly_cp_over_r,
    species_cp_over_r,
)
from pmodes.jit import njit, njit_inline
from pmodes.thermo.species import I_FUEL

MIN_BURNED_FRACTION_FOR_RECOVERY = 0.05

BurnedZone = namedtuple("BurnedZone", (
    "x",  # mole fractions of the 12 product species
    "moles",
    "c_low",  # lumped NASA-7 coefficients of the moles (mixture.accumulate_product_coefficients)
    "c_high",
))

# The two zones as the per-step kernels see them: values only (7-tuples of lumped NASA-7 coefficients, floats),
# which they take without reference counting. Rebuilt when the burned zone changes (:func:`with_burned_zone`).
CylinderGas = namedtuple("CylinderGas", (
    "c_u_low",  # lumped NASA-7 coefficients of the unburned zone's product species (low, high range)
    "c_u_high",
    "c_b_low",  # and of the burned zone
    "c_b_high",
    "n_u",  # unburned-zone product moles
    "n_u_with_fuel",  # and with the fuel vapour
    "n_fuel_vapour",
    "n_b",  # burned-zone moles
    "injected_enthalpy_over_r",  # CI: n_f h_inj/R [mol K] of the injected liquid fuel (0 for SI)
))


@njit_inline
def new_burned_zone():
    """An empty :data:`BurnedZone` (set at ignition)."""
    return BurnedZone(x=np.zeros(N_PRODUCTS), moles=np.zeros(N_PRODUCTS), c_low=np.zeros(7), c_high=np.zeros(7))


@njit_inline
def cylinder_gas(fresh, charge, zone, n_b_total):
    """The :data:`CylinderGas` of the charge and the burned zone ``zone`` of ``n_b_total`` moles."""
    return CylinderGas(
        c_u_low=coefficient_tuple(charge.c_u_low),
        c_u_high=coefficient_tuple(charge.c_u_high),
        c_b_low=coefficient_tuple(zone.c_low),
        c_b_high=coefficient_tuple(zone.c_high),
        n_u=charge.n_u_total,
        n_u_with_fuel=charge.n_u_total_with_fuel,
        n_fuel_vapour=fresh.n_f_u,
        n_b=n_b_total,
        injected_enthalpy_over_r=fresh.n_f * fresh.h_injected_over_r,
    )


@njit_inline
def with_burned_zone(gas, zone, n_b_total):
    """``gas`` with the burned zone ``zone`` of ``n_b_total`` moles."""
    return CylinderGas(
        c_u_low=gas.c_u_low,
        c_u_high=gas.c_u_high,
        c_b_low=coefficient_tuple(zone.c_low),
        c_b_high=coefficient_tuple(zone.c_high),
        n_u=gas.n_u,
        n_u_with_fuel=gas.n_u_with_fuel,
        n_fuel_vapour=gas.n_fuel_vapour,
        n_b=n_b_total,
        injected_enthalpy_over_r=gas.injected_enthalpy_over_r,
    )


@njit
def set_burned_moles(table, b_u, zone):
    """Scale the zone's mole fractions to the charge's atoms ``b_u``; return its total moles."""
    n_b_total = total_moles_from_fractions(b_u, zone.x)
    for j in range(N_PRODUCTS):
        zone.moles[j] = n_b_total * zone.x[j]
    accumulate_product_coefficients(table, zone.moles, zone.c_low, zone.c_high)
    return n_b_total


@njit
def ignite_burned_zone(table, charge, burn, zone, elements, seed_state, t_u, p_pa):
    """Seed the burned gas at the spark / start of combustion; return (T_ad, burned-zone moles).

    The adiabatic-flame products of the elements' reactants at the unburned state (t_u, p_pa) go into
    ``elements.seed_x`` and ``seed_state`` (warm-starting the first element). T_ad is NaN when equilibrium fails.
    """
    seed_x = elements.seed_x
    t_ad = flame_temperature(table, reactant_enthalpy_over_r(table, elements.reactants, t_u) + burn.h_elem_extra,
                             elements.atoms, p_pa, seed_state, seed_x, 2500.0, 2500.0)
    if not (t_ad > 0.0):
        return t_ad, math.nan
    for j in range(N_PRODUCTS):
        zone.x[j] = charge.x_res_gas[j] if burn.ci else seed_x[j]
    return t_ad, set_burned_moles(table, charge.b_u, zone)


@njit_inline
def isentropic_temperature_k(t_k, log_pressure_ratio, gas, t_mid):
    """Burned gas at t_k compressed by exp(log_pressure_ratio) with its real c_p (midpoint rule in ln T)."""
    cp_b = poly_cp_over_r(gas.c_b_low if t_k < t_mid else gas.c_b_high, t_k) / gas.n_b
    return t_k * math.exp(log_pressure_ratio / cp_b)


@njit_inline
def zone_temperatures(table, gas, t_u, t_b, p_pa, p_new_pa, t_new, n_mix, x_b):
    """(T_u, T_b) at the end of a step from p_pa to p_new_pa, with mean temperature t_new of n_mix moles."""
    t_mid = table[0, COL_T_MID]
    # unburned end gas: isentropic with real c_p (midpoint rule in ln T)
    cp_u = (poly_cp_over_r(gas.c_u_low if t_u < t_mid else gas.c_u_high, t_u)
            + gas.n_fuel_vapour * species_cp_over_r(table, I_FUEL, t_u)) / gas.n_u_with_fuel
    t_u = t_u * math.exp(math.log(p_new_pa / p_pa) / cp_u)
    if x_b > MIN_BURNED_FRACTION_FOR_RECOVERY:
        t_b = (n_mix * t_new - (1.0 - x_b) * gas.n_u_with_fuel * t_u) / (x_b * gas.n_b)
    else:
        # too little burned mass for the volume constraint: the first gas follows an isentrope
        t_b = isentropic_temperature_k(t_b, math.log(p_new_pa / p_pa), gas, t_mid)
    return t_u, t_b

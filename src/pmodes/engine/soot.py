"""Diesel soot: Hiroyasu formation and Nagle-Strickland-Constable oxidation (docs/physics.md §11).

- Formation (Hiroyasu & Kadota, SAE 760129): dm_sf/dt = A_f m_fg p^0.5 exp(-E_sf/(R T)), with m_fg the fuel
  vapour injected but not yet burned [kg], p in bar, E_sf = 12,500 cal/mol; A_f [1/(s bar^0.5)] is calibrated
  (:data:`pmodes.engine.api.SOOT_FORMATION_COEFFICIENT`).
- Oxidation (Nagle & Strickland-Constable 1962; units g, cm, s, atm, cal/mol):
  k_A = 20 exp(-30,000/RT), k_B = 4.46e-3 exp(-15,200/RT), k_T = 1.51e5 exp(-97,000/RT),
  k_Z = 21.3 exp(4,100/RT); x = 1/(1 + k_T/(k_B p_O2));
  w = 12 [k_A p_O2 x/(1 + k_Z p_O2) + k_B p_O2 (1 - x)] g/(cm^2 s); for spherical particles of density
  rho_s = 2.0 g/cm^3 and diameter D_s = 25 nm, dm_so/dt = (6/(rho_s D_s)) m_s w.
- The step solves dm_s/dt = F - k_ox m_s exactly for the step's F and k_ox (the exponential relaxation to
  F/k_ox), so it is stable and accurate at any crank-angle step, however fast the oxidation.
- In the cylinder (:func:`cylinder_soot_step`): m_fg is the fuel injected (linear in crank angle over the
  injection duration) but not yet burned, and both rates act at the temperature of the diffusion-flame gas
  (the mean of the born burned-gas elements; the burned zone before the first is born) with the O2 of the
  lean burned zone.
"""

from __future__ import annotations

import math

from pmodes.jit import njit, njit_inline

R_CAL_PER_MOL_K = 1.98720425864083
FORMATION_ACTIVATION_CAL_PER_MOL = 12500.0
SOOT_DENSITY_G_PER_CM3 = 2.0
SOOT_DIAMETER_CM = 25.0e-7


@njit
def nsc_surface_rate_g_per_cm2_s(temperature_k, p_o2_atm):
    """Nagle-Strickland-Constable specific surface oxidation rate w [g/(cm^2 s)]."""
    if p_o2_atm <= 0.0:
        return 0.0
    rt = R_CAL_PER_MOL_K * temperature_k
    k_a = 20.0 * math.exp(-30000.0 / rt)
    k_b = 4.46e-3 * math.exp(-15200.0 / rt)
    k_t = 1.51e5 * math.exp(-97000.0 / rt)
    k_z = 21.3 * math.exp(4100.0 / rt)
    x = 1.0 / (1.0 + k_t / (k_b * p_o2_atm))
    return 12.0 * (k_a * p_o2_atm * x / (1.0 + k_z * p_o2_atm) + k_b * p_o2_atm * (1.0 - x))


@njit
def soot_oxidation_rate_per_s(temperature_k, p_o2_atm):
    """First-order soot oxidation rate 6 w/(rho_s D_s) [1/s]."""
    return 6.0 / (SOOT_DENSITY_G_PER_CM3 * SOOT_DIAMETER_CM) * nsc_surface_rate_g_per_cm2_s(temperature_k, p_o2_atm)


@njit
def hiroyasu_formation_kg_per_s(fuel_vapour_kg, pressure_bar, temperature_k, formation_coefficient):
    """Hiroyasu soot formation rate A_f m_fg p^0.5 exp(-E_sf/(R T)) [kg/s]."""
    if fuel_vapour_kg <= 0.0:
        return 0.0
    return formation_coefficient * fuel_vapour_kg * math.sqrt(max(pressure_bar, 0.0)) * math.exp(
        -FORMATION_ACTIVATION_CAL_PER_MOL / (R_CAL_PER_MOL_K * temperature_k))


@njit
def soot_step(soot_kg, formation_kg_per_s, oxidation_per_s, dt_s):
    """Soot mass after one step [kg]: dm/dt = F - k m solved exactly for F, k constant over the step."""
    kdt = oxidation_per_s * dt_s
    if kdt < 1e-12:
        return soot_kg + dt_s * formation_kg_per_s
    decay = math.exp(-kdt)
    return soot_kg * decay + formation_kg_per_s / oxidation_per_s * (1.0 - decay)


@njit_inline
def cylinder_soot_step(soot_kg, t_soot_k, injected_fraction, x_b, m_fuel_kg, p_pa, x_o2, formation_coefficient,
                       dt_s):
    """CI soot mass after one crank-angle step ending at pressure ``p_pa`` [kg].

    ``t_soot_k``: the temperature of the diffusion-flame gas; ``x_o2``: the O2 mole fraction of the burned zone.
    """
    vapour = max(injected_fraction - x_b, 0.0) * m_fuel_kg
    formation = hiroyasu_formation_kg_per_s(vapour, p_pa * 1e-5, t_soot_k, formation_coefficient)
    oxidation = soot_oxidation_rate_per_s(t_soot_k, x_o2 * p_pa / 101325.0)
    return soot_step(soot_kg, formation, oxidation, dt_s)

"""Compression-ignition heat release: injection, ignition delay, premixed fraction and double Wiebe.

- Injection duration from the orifice equation (Heywood §10.5): the fuel flow of ``n_holes`` holes of
  diameter d is mdot = C_d n_holes (pi d^2/4) sqrt(2 rho_f dp), dp = p_rail - p_cyl, so the injection lasts
  t_inj = m_f / mdot; in crank angle theta_inj = 6 N t_inj [deg].
- Ignition delay, Hardenberg & Hase (SAE 790493; Heywood eq. 10.37; docs/physics.md §6):
  tau_id[deg CA] = (0.36 + 0.22 S_p) exp[E_A (1/(R T) - 1/17190) (21.2/(p - 12.4))^0.63],
  E_A [J/mol] = 618,840/(CN + 25), T [K] and p [bar] at TDC of a polytropic compression from IVC, S_p in m/s.
- Premixed fraction, Watson, Pilley & Marzouk (SAE 800029): beta = 1 - 0.926 phi^0.37 / tau_id[ms]^0.26,
  clipped to [BETA_MIN, BETA_MAX].
- Double Wiebe (Miyamoto et al., SAE 850107): x_b = beta W_p + (1 - beta) W_d, each W = 1 - exp(-a y^(m+1)),
  y = (theta - theta_soc)/dtheta, renormalised by 1 - exp(-a) as the SI Wiebe of
  :mod:`pmodes.engine.combustion`. a = 6.9; premixed m_p = 2, dtheta_p given; diffusion m_d = 0.8,
  dtheta_d = dtheta_d0 + k_inj theta_inj (the diffusion burn is controlled by the injection rate).

All angles in degrees after firing TDC unless the name says otherwise.
"""

from __future__ import annotations

import math

from pmodes.jit import njit
from pmodes.thermo.species import R_J_PER_MOL_K

DOUBLE_WIEBE_A = 6.9
PREMIXED_WIEBE_M = 2.0
DIFFUSION_WIEBE_M = 0.8
# Polytropic exponent of the compression used to evaluate the delay at TDC (docs/physics.md §6: n ~ 1.35).
DELAY_POLYTROPIC_EXPONENT = 1.35
# The correlation's pressure term diverges at 12.4 bar; low-pressure states are floored just above it.
DELAY_MIN_PRESSURE_BAR = 14.0
BETA_MIN = 0.02
BETA_MAX = 0.95
# Cylinder pressure during injection assumed in the orifice equation (only sqrt(p_rail - p_cyl) matters).
INJECTION_CYLINDER_PRESSURE_PA = 6.0e6


@njit
def hardenberg_hase_delay_deg(temperature_k, pressure_bar, mean_piston_speed_m_per_s, cetane_number):
    """Ignition delay [deg CA] of Hardenberg & Hase at the TDC state (module docstring)."""
    p = max(pressure_bar, DELAY_MIN_PRESSURE_BAR)
    activation = 618840.0 / (cetane_number + 25.0)
    exponent = activation * (1.0 / (R_J_PER_MOL_K * temperature_k) - 1.0 / 17190.0) * (21.2 / (p - 12.4)) ** 0.63
    return (0.36 + 0.22 * mean_piston_speed_m_per_s) * math.exp(exponent)


@njit
def tdc_state(ivc_temperature_k, ivc_pressure_pa, ivc_volume_m3, clearance_volume_m3):
    """(T [K], p [Pa]) at TDC of a polytropic compression from IVC (n = DELAY_POLYTROPIC_EXPONENT)."""
    ratio = ivc_volume_m3 / clearance_volume_m3
    t = ivc_temperature_k * ratio ** (DELAY_POLYTROPIC_EXPONENT - 1.0)
    p = ivc_pressure_pa * ratio**DELAY_POLYTROPIC_EXPONENT
    return t, p


@njit
def watson_premixed_fraction(phi, delay_ms):
    """Premixed burn fraction beta of Watson et al. (module docstring), clipped to [BETA_MIN, BETA_MAX]."""
    beta = 1.0 - 0.926 * phi**0.37 / max(delay_ms, 1e-3) ** 0.26
    return min(max(beta, BETA_MIN), BETA_MAX)


@njit
def injection_duration_deg(fuel_mass_kg, rpm, rail_pressure_pa, n_holes, hole_diameter_m, discharge_coefficient,
                           fuel_density_kg_per_m3):
    """Injection duration [deg CA] of ``fuel_mass_kg`` per cycle through the nozzle (orifice equation)."""
    dp = max(rail_pressure_pa - INJECTION_CYLINDER_PRESSURE_PA, 1.0e6)
    area = n_holes * 0.25 * math.pi * hole_diameter_m * hole_diameter_m
    mass_flow = discharge_coefficient * area * math.sqrt(2.0 * fuel_density_kg_per_m3 * dp)
    return 6.0 * rpm * fuel_mass_kg / mass_flow


@njit
def _wiebe(y, m):
    if y <= 0.0:
        return 0.0
    if y >= 1.0:
        return 1.0
    return (1.0 - math.exp(-DOUBLE_WIEBE_A * y ** (m + 1.0))) / (1.0 - math.exp(-DOUBLE_WIEBE_A))


@njit
def double_wiebe_burned_fraction(theta_deg, theta_start_deg, beta, premixed_duration_deg, diffusion_duration_deg):
    """Burned (fuel) mass fraction x_b(theta) in [0, 1] of the premixed + diffusion double Wiebe."""
    if theta_deg <= theta_start_deg:
        return 0.0
    dtheta = theta_deg - theta_start_deg
    return (beta * _wiebe(dtheta / premixed_duration_deg, PREMIXED_WIEBE_M)
            + (1.0 - beta) * _wiebe(dtheta / diffusion_duration_deg, DIFFUSION_WIEBE_M))


@njit
def double_wiebe_angle_at_fraction(fraction, theta_start_deg, beta, premixed_duration_deg, diffusion_duration_deg):
    """Crank angle [deg] where the double Wiebe reaches ``fraction`` (bisection; x_b is monotone)."""
    lo = theta_start_deg
    hi = theta_start_deg + max(premixed_duration_deg, diffusion_duration_deg)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if double_wiebe_burned_fraction(mid, theta_start_deg, beta, premixed_duration_deg,
                                        diffusion_duration_deg) < fraction:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)

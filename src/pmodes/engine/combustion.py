"""Spark-ignition heat release: Wiebe burn law and a flame-speed-scaled burn duration.

- Wiebe function (Heywood eq. 9.23; docs/physics.md §6): x_b = 1 - exp(-a y^(m+1)), y = (theta - theta_0)/dtheta,
  renormalised by 1 - exp(-a) so that the charge is fully burned at the end of the duration.
- Laminar flame speed, Metghalchi & Keck (1982), with the Rhodes & Keck (1985) dilution factor.
- Burn duration, turbulent-flame scaling (docs/physics.md §6): S_T ~ u'^q S_L^(1-q) with u' ~ mean piston speed,
  so dtheta ~ N^(1-q) (S_L,ref/S_L)^(1-q) relative to a reference duration.
"""

from __future__ import annotations

import math

from pmodes.jit import njit

WIEBE_A = 5.0
WIEBE_M = 2.0
# Turbulent-flame exponent q (docs/physics.md §6: 0.6-0.7) and the reference point of the duration model.
FLAME_EXPONENT_Q = 0.65
REFERENCE_DURATION_DEG = 55.0
REFERENCE_SPEED_RPM = 2000.0
# Reference unburned state for S_L,ref: phi = 1, 10 % dilution, typical spark-time end gas.
REFERENCE_UNBURNED_TEMPERATURE_K = 650.0
REFERENCE_PRESSURE_PA = 8.0e5
REFERENCE_DILUTION = 0.10
# Water vapour slows the flame more than burned-gas diluent per mole (docs/physics.md §6: 1.2-1.5x).
WATER_DILUTION_WEIGHT = 1.35


@njit
def wiebe_burned_fraction(theta_deg, theta_start_deg, duration_deg):
    """Renormalised Wiebe burned mass fraction x_b(theta) in [0, 1]."""
    if theta_deg <= theta_start_deg:
        return 0.0
    y = (theta_deg - theta_start_deg) / duration_deg
    if y >= 1.0:
        return 1.0
    return (1.0 - math.exp(-WIEBE_A * y ** (WIEBE_M + 1.0))) / (1.0 - math.exp(-WIEBE_A))


@njit
def wiebe_angle_at_fraction(fraction, theta_start_deg, duration_deg):
    """Crank angle [deg] at which the renormalised Wiebe function reaches ``fraction`` (CA10/50/90)."""
    target = fraction * (1.0 - math.exp(-WIEBE_A))
    return theta_start_deg + duration_deg * (-math.log(1.0 - target) / WIEBE_A) ** (1.0 / (WIEBE_M + 1.0))


@njit
def laminar_flame_speed_m_per_s(phi, unburned_temperature_k, pressure_pa, dilution, phi_m, b_m, b_phi):
    """Metghalchi-Keck laminar flame speed [m/s].

    S_L = S_L0 (T_u/298)^alpha (p/1 atm)^beta (1 - 2.06 x_dil^0.77), S_L0 = B_m + B_phi (phi - phi_m)^2,
    alpha = 2.18 - 0.8 (phi - 1), beta = -0.16 + 0.22 (phi - 1); B_m, B_phi in m/s. Floored at 2 % of the
    undiluted value so that heavy dilution slows but never stops the flame (misfire is not modelled).
    """
    s_l0 = max(b_m + b_phi * (phi - phi_m) ** 2, 0.02)
    alpha = 2.18 - 0.8 * (phi - 1.0)
    beta = -0.16 + 0.22 * (phi - 1.0)
    base = s_l0 * (unburned_temperature_k / 298.0) ** alpha * (pressure_pa / 101325.0) ** beta
    dilution_factor = 1.0 - 2.06 * max(dilution, 0.0) ** 0.77
    return base * max(dilution_factor, 0.02)


@njit
def burn_duration_deg(rpm, phi, unburned_temperature_k, pressure_pa, dilution, phi_m, b_m, b_phi):
    """0-100 % Wiebe burn duration [deg CA] from rpm and the laminar flame speed at the spark-time state."""
    s_l = laminar_flame_speed_m_per_s(phi, unburned_temperature_k, pressure_pa, dilution, phi_m, b_m, b_phi)
    s_l_ref = laminar_flame_speed_m_per_s(
        1.0, REFERENCE_UNBURNED_TEMPERATURE_K, REFERENCE_PRESSURE_PA, REFERENCE_DILUTION, phi_m, b_m, b_phi
    )
    exponent = 1.0 - FLAME_EXPONENT_Q
    duration = REFERENCE_DURATION_DEG * (rpm / REFERENCE_SPEED_RPM) ** exponent * (s_l_ref / s_l) ** exponent
    return min(max(duration, 20.0), 140.0)

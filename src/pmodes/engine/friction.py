"""Friction mean effective pressure correlations (docs/physics.md §12).

- SI: Barnes-Moss as reproduced by Heywood (1988) eq. 13.15, tfmep[bar] = 0.97 + 0.15 (N/1000) + 0.05 (N/1000)^2.
- CI: Chen & Flynn (SAE 650733), fmep[bar] = C0 + C1 p_max[bar] + C2 S_p + C3 S_p^2 with S_p the mean piston
  speed [m/s]. Constants: the common starting values of docs/physics.md §12 (C0 0.14-0.4, C1 0.005, C2 0.09-0.16,
  C3 0-9e-4): C0 = 0.4 bar (the upper end: it carries the common-rail high-pressure pump, ~1-2 kW), C1 = 0.005,
  C2 = 0.09 bar s/m, C3 = 9e-4 bar s^2/m^2 (FMEP ~1.2 bar at 1,500 rpm part load, ~2.3 bar at 4,000 rpm
  full load).
"""

from __future__ import annotations

from pmodes.jit import njit

CHEN_FLYNN_C0_BAR = 0.4
CHEN_FLYNN_C1 = 0.005
CHEN_FLYNN_C2_BAR_S_PER_M = 0.09
CHEN_FLYNN_C3_BAR_S2_PER_M2 = 9.0e-4


@njit
def barnes_moss_fmep_bar(rpm):
    """Barnes-Moss total friction mep [bar] (Heywood eq. 13.15)."""
    n_krpm = rpm / 1000.0
    return 0.97 + 0.15 * n_krpm + 0.05 * n_krpm * n_krpm


@njit
def chen_flynn_fmep_bar(peak_pressure_bar, mean_piston_speed_m_per_s):
    """Chen-Flynn friction mep [bar] from peak cylinder pressure [bar] and mean piston speed [m/s]."""
    s = mean_piston_speed_m_per_s
    return (CHEN_FLYNN_C0_BAR + CHEN_FLYNN_C1 * peak_pressure_bar + CHEN_FLYNN_C2_BAR_S_PER_M * s
            + CHEN_FLYNN_C3_BAR_S2_PER_M2 * s * s)

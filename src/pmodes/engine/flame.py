"""Constant-pressure adiabatic flame temperature with equilibrium (dissociated) products.

Solves H_products(T) = H_reactants at fixed p and element amounts b by a secant iteration on
f(T) = N(T) sum_j x_j(T) (u_j/R + T) - H_reactants/R, re-tracking the equilibrium products
(:func:`pmodes.thermo.equilibrium.equilibrium_track_tol`, warm-started) at every iterate; the first slope is
the frozen c_p. It seeds the burned zone at ignition and births every burned-gas element (Heywood §4.7).
"""

from __future__ import annotations

import math

from pmodes.engine.composition import total_moles_from_fractions
from pmodes.engine.mixture import N_PRODUCTS, species_cp_over_r, species_u_over_r
from pmodes.jit import njit
from pmodes.thermo.equilibrium import equilibrium_track_tol, predict_state

# Acceptance tolerance of the warm-started equilibrium tracking (relative element-balance residual after a
# Newton step) where the products set an energy: the flame and the mean burned zone.
MEAN_ZONE_TOLERANCE = 1e-5


@njit
def flame_temperature(table, h_reactants_over_r, b, p_pa, state, x_out, t_guess, t_state):
    """Constant-pressure adiabatic flame temperature of reactants with enthalpy H/R and elements b.

    Secant iteration on f(T) = H_products(T) - H_reactants, with the equilibrium products re-tracked
    (warm state, last solved at ``t_state`` and ``p_pa``) at every iterate; the first slope is the frozen
    c_p. Returns NaN when equilibrium fails.
    """
    t_solved = t_state
    t0 = t_guess
    f0 = 0.0
    slope = 0.0
    t_prev = t_guess
    for iteration in range(20):
        predict_state(table, state, t_solved, p_pa, t0, p_pa, x_out)
        it = equilibrium_track_tol(table, t0, p_pa, b, state, x_out, 2, MEAN_ZONE_TOLERANCE)
        if it < 0:
            return math.nan
        t_solved = t0
        n_total = total_moles_from_fractions(b, x_out)
        h = 0.0
        cp = 0.0
        for j in range(N_PRODUCTS):
            if x_out[j] > 0.0:
                h += x_out[j] * (species_u_over_r(table, j, t0) + t0)
                cp += x_out[j] * species_cp_over_r(table, j, t0)
        f = n_total * h - h_reactants_over_r
        if iteration == 0:
            slope = n_total * cp
        else:
            if t0 != t_prev:
                secant = (f - f0) / (t0 - t_prev)
                if secant > 0.0:
                    slope = secant
        dt = f / slope
        if dt > 500.0:
            dt = 500.0
        elif dt < -500.0:
            dt = -500.0
        t_prev = t0
        f0 = f
        t0 = min(max(t0 - dt, 1000.0), 3600.0)
        if abs(dt) < 0.05:
            return t0
    return math.nan

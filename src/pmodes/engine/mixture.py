"""Fast ideal-gas mixture energy for the cycle kernel.

NASA-7 properties are linear in the polynomial coefficients, so the 12 product species of a mixture with
fixed composition collapse into one 7-coefficient polynomial per temperature range (all 12 share
T_mid = 1000 K in GRI-Mech 3.0, checked at import by :func:`check_common_midpoint`). The fuel vapour keeps
its own polynomial. Energies are absolute (formation included), so burning at constant internal energy
releases the heat of reaction without a separate heat-release term.
"""

from __future__ import annotations

import numpy as np

from pmodes.jit import njit
from pmodes.thermo.nasa7 import cp_R, h_RT

N_PRODUCTS = 12
COL_T_MID = 1
COL_LOW = 3
COL_HIGH = 10


def check_common_midpoint(table: np.ndarray) -> float:
    """Return the common T_mid of the 12 product species; raise if they differ."""
    t_mid = table[:N_PRODUCTS, COL_T_MID]
    if not np.allclose(t_mid, t_mid[0]):
        raise ValueError(f"product species need a common NASA-7 midpoint temperature, got {t_mid}")
    return float(t_mid[0])


@njit
def accumulate_product_coefficients(table, moles, out_low, out_high):
    """out = sum_j n_j a_j over the 12 product species (low and high ranges); returns sum_j n_j."""
    total = 0.0
    for c in range(7):
        out_low[c] = 0.0
        out_high[c] = 0.0
    for j in range(N_PRODUCTS):
        n = moles[j]
        if n != 0.0:
            total += n
            for c in range(7):
                out_low[c] += n * table[j, COL_LOW + c]
                out_high[c] += n * table[j, COL_HIGH + c]
    return total


@njit
def coefficient_tuple(c):
    """The 7 lumped coefficients of ``c`` as a tuple.

    A tuple is a value: the per-step kernels take it without numba's reference counting, which costs two
    atomic operations per array argument and call. The polynomial kernels below accept either.
    """
    return (c[0], c[1], c[2], c[3], c[4], c[5], c[6])


@njit
def poly_u_over_r(c, total_moles, t):
    """U/R [mol K] of a lumped polynomial: sum n (h/R) - N T."""
    return (
        t * (c[0] + t * (c[1] / 2.0 + t * (c[2] / 3.0 + t * (c[3] / 4.0 + t * c[4] / 5.0))))
        + c[5]
        - total_moles * t
    )


@njit
def poly_cv_over_r(c, total_moles, t):
    """C_v/R [mol] of a lumped polynomial: sum n (c_p/R) - N."""
    return c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * c[4]))) - total_moles


@njit
def poly_cp_over_r(c, t):
    """C_p/R [mol] of a lumped polynomial."""
    return c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * c[4])))


@njit
def species_u_over_r(table, j, t):
    """u/R [K] of one mole of species j (absolute, formation included): T (h/RT - 1)."""
    return t * (h_RT(table, j, t) - 1.0)


@njit
def species_cp_over_r(table, j, t):
    """c_p/R of species j (:func:`pmodes.thermo.nasa7.cp_R`)."""
    return cp_R(table, j, t)


@njit
def mixture_u_cv_over_r(c_low, c_high, t_mid, products_moles, table, fuel_index, fuel_moles, t):
    """(U/R, C_v/R) of a lumped product polynomial plus ``fuel_moles`` of fuel vapour at temperature t."""
    if t < t_mid:
        u = poly_u_over_r(c_low, products_moles, t)
        cv = poly_cv_over_r(c_low, products_moles, t)
    else:
        u = poly_u_over_r(c_high, products_moles, t)
        cv = poly_cv_over_r(c_high, products_moles, t)
    if fuel_moles != 0.0:
        u += fuel_moles * species_u_over_r(table, fuel_index, t)
        cv += fuel_moles * (species_cp_over_r(table, fuel_index, t) - 1.0)
    return u, cv


@njit
def mixture_cp_over_r(table, moles, n_species, t):
    """C_p/R [mol] of a mixture given species moles (first n_species rows of the table)."""
    total = 0.0
    for j in range(n_species):
        if moles[j] != 0.0:
            total += moles[j] * species_cp_over_r(table, j, t)
    return total

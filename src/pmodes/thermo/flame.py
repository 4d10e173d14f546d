"""Constant-pressure adiabatic flame temperature with equilibrium products.

Energy balance at constant pressure (Heywood 1988, §3.6; Turns, *An Introduction to Combustion*, §2.5)::

    H_products(T_b, p) = sum_j n_prod,j(T_b, p) h°_j(T_b) = sum_k n_react,k h°_k(T_u) = H_reactants

with the products in chemical equilibrium (:mod:`pmodes.thermo.equilibrium`) and all enthalpies from the
same NASA-7 table (formation enthalpies included). The scalar equation is solved by a safeguarded secant
method on a bracket [max(T_u, 400 K), 4000 K]; each evaluation is a warm-started equilibrium solve.
"""

from __future__ import annotations

import math

import numpy as np

from pmodes.jit import njit
from pmodes.thermo.equilibrium import (
    EquilibriumError,
    P_MAX_PA,
    P_MIN_PA,
    _check_number,
    _state_text,
    equilibrium_kernel,
    new_state,
)
from pmodes.thermo.fuel import ISO_OCTANE, Fuel
from pmodes.thermo.nasa7 import h_RT
from pmodes.thermo.species import (
    DRY_AIR_MOLE_FRACTIONS,
    ELEMENT_MATRIX,
    I_FUEL,
    I_O2,
    N_ELEMENTS,
    N_PRODUCT_SPECIES,
    N_TABLE_SPECIES,
    R_J_PER_MOL_K,
    SPECIES,
    species_table,
)

_A = np.ascontiguousarray(ELEMENT_MATRIX)
T_B_MAX_K = 4000.0
T_B_MIN_K = 400.0


def fuel_element_vector(fuel: Fuel) -> np.ndarray:
    """Atoms of C, H, O, N, Ar in one fuel molecule, shape (5,) (the ``fuel_elements`` kernel argument)."""
    return np.array([fuel.C, fuel.H, fuel.O, fuel.N, 0.0])


@njit
def _product_enthalpy_J(table, T_K, p_Pa, b, state, x_out):
    """Total enthalpy [J] of the equilibrium products of element amounts b at (T, p); NaN on failure."""
    if equilibrium_kernel(table, T_K, p_Pa, b, state, x_out) < 0:
        return math.nan
    atoms_per_molecule = 0.0
    h = 0.0
    for j in range(N_PRODUCT_SPECIES):
        s = 0.0
        for i in range(N_ELEMENTS):
            s += _A[j, i]
        atoms_per_molecule += x_out[j] * s
        h += x_out[j] * h_RT(table, j, T_K)
    b_total = 0.0
    for i in range(N_ELEMENTS):
        b_total += b[i]
    return b_total / atoms_per_molecule * R_J_PER_MOL_K * T_K * h


@njit
def adiabatic_flame_temperature_kernel(table, n_reactants, T_u_K, p_Pa, state, x_out, fuel_elements):
    """Constant-pressure adiabatic flame temperature [K] of reactants ``n_reactants`` at T_u_K, p_Pa.

    Parameters
    ----------
    table : float64 array (13, 17)
        Property table, fuel in row 12 (:func:`pmodes.thermo.species.species_table`).
    n_reactants : float64 array (13,)
        Reactant amounts [mol]: the 12 product species (air, water, residual ...) then the fuel vapour.
    T_u_K, p_Pa : float
        Unburned temperature [K] and pressure [Pa].
    state : float64 array (6,)
        Equilibrium solver state (warm start; updated).
    x_out : float64 array (12,)
        Receives the equilibrium product mole fractions at T_b.
    fuel_elements : float64 array (5,)
        Atoms of C, H, O, N, Ar per fuel molecule (:func:`fuel_element_vector`); the table does not carry them.

    Returns
    -------
    float
        T_b [K], converged to 1e-6 K; NaN on failure (bad input, no equilibrium, no bracket).
    """
    if not (T_u_K > 0.0 and p_Pa > 0.0):
        return math.nan
    b = np.zeros(N_ELEMENTS)
    H_r = 0.0
    for j in range(N_TABLE_SPECIES):
        nj = n_reactants[j]
        if not nj >= 0.0:
            return math.nan
        if nj == 0.0:
            continue
        H_r += nj * R_J_PER_MOL_K * T_u_K * h_RT(table, j, T_u_K)
        for i in range(N_ELEMENTS):
            b[i] += nj * (_A[j, i] if j < N_PRODUCT_SPECIES else fuel_elements[i])
    lo = max(T_u_K, T_B_MIN_K)
    hi = T_B_MAX_K
    f_lo = _product_enthalpy_J(table, lo, p_Pa, b, state, x_out) - H_r
    if not f_lo <= 0.0:
        # products are already hotter than the reactants' enthalpy allows (e.g. no fuel): no flame
        return lo if abs(f_lo) <= 1e-9 * abs(H_r) + 1e-9 else math.nan
    f_hi = _product_enthalpy_J(table, hi, p_Pa, b, state, x_out) - H_r
    if not f_hi >= 0.0:
        return math.nan
    # start from the linear interpolant, then secant steps kept inside the bracket (bisection otherwise)
    T0 = lo
    f0 = f_lo
    T1 = lo - f_lo * (hi - lo) / (f_hi - f_lo)
    for _ in range(100):
        f1 = _product_enthalpy_J(table, T1, p_Pa, b, state, x_out) - H_r
        if not math.isfinite(f1):
            return math.nan
        if f1 > 0.0:
            hi = T1
            f_hi = f1
        else:
            lo = T1
            f_lo = f1
        denominator = f1 - f0
        T2 = T1 - f1 * (T1 - T0) / denominator if denominator != 0.0 else 0.5 * (lo + hi)
        if not (T2 > lo and T2 < hi):
            T2 = 0.5 * (lo + hi)
        if abs(T2 - T1) < 1e-6 or hi - lo < 1e-6:
            _product_enthalpy_J(table, T2, p_Pa, b, state, x_out)
            return T2
        T0 = T1
        f0 = f1
        T1 = T2
    return math.nan


def reactant_moles(fuel: Fuel = ISO_OCTANE, phi: float = 1.0, diluent_mole_fractions=None) -> np.ndarray:
    """Reactant amounts [mol per mol fuel], shape (13,): dry air at equivalence ratio ``phi`` plus diluents.

    Dry air per mol fuel: (a_s/phi)/x_O2,air mol of :data:`DRY_AIR_MOLE_FRACTIONS`, a_s = C + H/4 - O/2.
    ``diluent_mole_fractions`` maps product-species names (e.g. ``{"H2O": 0.1}``) to their mole fraction in
    the *whole* reactant mixture; the fuel and air are scaled down to make room.
    """
    phi = _check_number("phi", phi, 1e-3, 100.0)
    n = np.zeros(N_TABLE_SPECIES)
    n[:N_PRODUCT_SPECIES] = fuel.o2_per_fuel_mol / phi / DRY_AIR_MOLE_FRACTIONS[I_O2] * DRY_AIR_MOLE_FRACTIONS
    n[I_FUEL] = 1.0
    if diluent_mole_fractions:
        x = np.zeros(N_PRODUCT_SPECIES)
        for name, value in dict(diluent_mole_fractions).items():
            if name not in SPECIES:
                raise ValueError(f"diluent_mole_fractions: unknown species {name!r} (value {value!r})")
            x[SPECIES.index(name)] = _check_number(f"diluent_mole_fractions[{name!r}]", value, 0.0, 1.0)
        total_x = x.sum()
        if not total_x < 1.0:
            raise ValueError(f"diluent_mole_fractions: must sum to < 1, got {dict(diluent_mole_fractions)!r}")
        n_total = n.sum() / (1.0 - total_x)
        n[:N_PRODUCT_SPECIES] += x * n_total
    return n


def adiabatic_flame_temperature(
    T_K, p_Pa, fuel: Fuel = ISO_OCTANE, phi: float = 1.0, diluent_mole_fractions=None, return_composition=False
):
    """Constant-pressure adiabatic flame temperature [K] of a fuel/dry-air/diluent mixture, equilibrium products.

    Parameters
    ----------
    T_K : float
        Unburned-mixture temperature [K], 250-1500.
    p_Pa : float
        Pressure [Pa], 1e3-1e8.
    fuel : Fuel
        Fuel vapour (default :data:`ISO_OCTANE`).
    phi : float
        Fuel-air equivalence ratio.
    diluent_mole_fractions : mapping, optional
        Product species -> mole fraction in the whole reactant mixture (see :func:`reactant_moles`).
    return_composition : bool
        Also return the product mole fractions as a dict.

    Raises
    ------
    ValueError
        Invalid input (names the field and value).
    EquilibriumError
        When no flame temperature is found (states T, p and the elements).
    """
    T = _check_number("T_K", T_K, 250.0, 1500.0)
    p = _check_number("p_Pa", p_Pa, P_MIN_PA, P_MAX_PA)
    n = reactant_moles(fuel, phi, diluent_mole_fractions)
    table = species_table(fuel)
    fe = fuel_element_vector(fuel)
    x = np.zeros(N_PRODUCT_SPECIES)
    T_b = adiabatic_flame_temperature_kernel(table, n, T, p, new_state(), x, fe)
    if not math.isfinite(T_b):
        b = n[:N_PRODUCT_SPECIES] @ ELEMENT_MATRIX + n[I_FUEL] * fe
        raise EquilibriumError(f"adiabatic flame temperature failed for unburned {_state_text(T, p, b)}")
    if return_composition:
        return T_b, dict(zip(SPECIES, (float(v) for v in x)))
    return T_b

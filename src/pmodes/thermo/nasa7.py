"""NASA-7 polynomial kernels: species standard-state properties and ideal-gas mixture properties.

Equations (docs/physics.md §4; McBride, Gordon & Reno, NASA TM-4513, 1993), T in K::

    cp°/R  = a1 + a2 T + a3 T^2 + a4 T^3 + a5 T^4
    h°/RT  = a1 + a2 T/2 + a3 T^2/3 + a4 T^3/4 + a5 T^4/5 + a6/T
    s°/R   = a1 ln T + a2 T + a3 T^2/2 + a4 T^3/3 + a5 T^4/4 + a7
    g°/RT  = h°/RT - s°/R

The coefficient set is chosen by ``T <= T_mid`` (low range, as Cantera) or ``T > T_mid`` (high range); outside
``[T_low, T_high]`` the polynomial of the nearer range is extrapolated (callers validate T).

Ideal-gas mixture on mole amounts ``n`` (mol, any scale; x_j = n_j / sum n)::

    cp = sum x_j cp°_j            h = sum x_j h°_j            u = h - R T
    s  = sum x_j (s°_j - R ln(x_j p / p°))  (terms with x_j = 0 omitted)
    M  = sum x_j M_j              R_specific = R / M          gamma = cp / (cp - R)

All kernels take a property table (see :mod:`pmodes.thermo.species`) and are compiled with
:func:`pmodes.jit.njit`; ``kernel.py_func`` is the plain-Python reference.
"""

from __future__ import annotations

import math

from pmodes.jit import njit
from pmodes.thermo.species import P_REF_PA, R_J_PER_MOL_K


@njit
def _offset(table, j, T_K):
    """Column offset of the coefficient block (3 = low range, 10 = high range) for species j at T_K."""
    if T_K <= table[j, 1]:
        return 3
    return 10


@njit
def cp_R(table, j, T_K):
    """Standard-state heat capacity cp°/R [-] of species j at T_K [K] (NASA-7)."""
    o = _offset(table, j, T_K)
    return table[j, o] + T_K * (table[j, o + 1] + T_K * (table[j, o + 2] + T_K * (table[j, o + 3] + T_K * table[j, o + 4])))


@njit
def h_RT(table, j, T_K):
    """Standard-state enthalpy h°/(R T) [-] of species j at T_K [K] (NASA-7; includes formation enthalpy)."""
    o = _offset(table, j, T_K)
    return (
        table[j, o]
        + T_K
        * (
            table[j, o + 1] / 2.0
            + T_K * (table[j, o + 2] / 3.0 + T_K * (table[j, o + 3] / 4.0 + T_K * table[j, o + 4] / 5.0))
        )
        + table[j, o + 5] / T_K
    )


@njit
def s_R(table, j, T_K):
    """Standard-state entropy s°/R [-] at p° = 1 atm of species j at T_K [K] (NASA-7)."""
    o = _offset(table, j, T_K)
    return (
        table[j, o] * math.log(T_K)
        + T_K
        * (table[j, o + 1] + T_K * (table[j, o + 2] / 2.0 + T_K * (table[j, o + 3] / 3.0 + T_K * table[j, o + 4] / 4.0)))
        + table[j, o + 6]
    )


@njit
def gibbs_RT_all(table, T_K, out):
    """Fill ``out[:n]`` with g°_j/(R T) = h°/RT - s°/R [-] for all n species of ``table`` at T_K [K].

    Returns ``out``. One logarithm is shared by all species (this is the hot path of the equilibrium solver).
    """
    n = table.shape[0]
    lnT = math.log(T_K)
    T2 = T_K * T_K
    T3 = T2 * T_K
    T4 = T3 * T_K
    for j in range(n):
        o = 3 if T_K <= table[j, 1] else 10
        a1 = table[j, o]
        a2 = table[j, o + 1]
        a3 = table[j, o + 2]
        a4 = table[j, o + 3]
        a5 = table[j, o + 4]
        # g/RT = a1 (1 - ln T) - a2 T/2 - a3 T^2/6 - a4 T^3/12 - a5 T^4/20 + a6/T - a7
        out[j] = (
            a1 * (1.0 - lnT)
            - a2 * T_K / 2.0
            - a3 * T2 / 6.0
            - a4 * T3 / 12.0
            - a5 * T4 / 20.0
            + table[j, o + 5] / T_K
            - table[j, o + 6]
        )
    return out


@njit
def _total(n):
    total = 0.0
    for j in range(n.shape[0]):
        total += n[j]
    return total


@njit
def mix_cp_J_per_mol_K(table, n, T_K):
    """Mixture molar heat capacity at constant pressure [J/(mol K)] of mole amounts ``n`` at T_K [K]."""
    total = _total(n)
    acc = 0.0
    for j in range(n.shape[0]):
        if n[j] != 0.0:
            acc += n[j] * cp_R(table, j, T_K)
    return R_J_PER_MOL_K * acc / total


@njit
def mix_h_J_per_mol(table, n, T_K):
    """Mixture molar enthalpy [J/mol] (formation enthalpy included, NASA reference) at T_K [K]."""
    total = _total(n)
    acc = 0.0
    for j in range(n.shape[0]):
        if n[j] != 0.0:
            acc += n[j] * h_RT(table, j, T_K)
    return R_J_PER_MOL_K * T_K * acc / total


@njit
def mix_u_J_per_mol(table, n, T_K):
    """Mixture molar internal energy u = h - R T [J/mol] at T_K [K]."""
    return mix_h_J_per_mol(table, n, T_K) - R_J_PER_MOL_K * T_K


@njit
def mix_s_J_per_mol_K(table, n, T_K, p_Pa):
    """Mixture molar entropy [J/(mol K)] at T_K [K], p_Pa [Pa], ideal mixing: sum x_j (s°_j - R ln(x_j p/p°))."""
    total = _total(n)
    lnp = math.log(p_Pa / P_REF_PA)
    acc = 0.0
    for j in range(n.shape[0]):
        if n[j] > 0.0:
            x = n[j] / total
            acc += x * (s_R(table, j, T_K) - math.log(x) - lnp)
    return R_J_PER_MOL_K * acc


@njit
def mix_molar_mass_kg_per_mol(molar_mass_kg_per_mol, n):
    """Mixture molar mass [kg/mol] of mole amounts ``n``; ``molar_mass_kg_per_mol`` has one entry per species."""
    total = _total(n)
    acc = 0.0
    for j in range(n.shape[0]):
        acc += n[j] * molar_mass_kg_per_mol[j]
    return acc / total


@njit
def mix_gamma(table, n, T_K):
    """Ratio of specific heats gamma = cp/cv = cp/(cp - R) [-] of the frozen ideal-gas mixture at T_K [K]."""
    cp = mix_cp_J_per_mol_K(table, n, T_K)
    return cp / (cp - R_J_PER_MOL_K)


@njit
def mix_R_J_per_kg_K(molar_mass_kg_per_mol, n):
    """Specific gas constant R/M [J/(kg K)] of mole amounts ``n``."""
    return R_J_PER_MOL_K / mix_molar_mass_kg_per_mol(molar_mass_kg_per_mol, n)

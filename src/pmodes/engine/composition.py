"""Element and enthalpy books of the kernel's mixtures (12 product species + the fuel, NASA-7 table rows).

- Element amounts b_e = sum_j a_je n_j + a_fuel,e n_fuel (C, H, O, N, Ar; the fuel carries no Ar).
- Total moles of a composition x_j holding given atoms: N = sum_e b_e / sum_e sum_j a_je x_j, from the total
  atom count, so an element absent from the mixture cannot make it singular.
- Reactant enthalpy H/R = sum_j n_j (u_j/R + T) of the ideal-gas charge (absolute, formation included).
"""

from __future__ import annotations

from pmodes.engine.mixture import N_PRODUCTS, species_u_over_r
from pmodes.jit import njit
from pmodes.thermo.species import ELEMENT_MATRIX


@njit
def reactant_enthalpy_over_r(table, n_all, t):
    """H/R [mol K] of the unburned charge (12 species + fuel) at temperature t."""
    h = 0.0
    for j in range(N_PRODUCTS + 1):
        if n_all[j] != 0.0:
            h += n_all[j] * (species_u_over_r(table, j, t) + t)
    return h


@njit
def element_amounts(table, moles, fuel_moles, fuel_atoms, out):
    """Atoms of C, H, O, N, Ar [mol] in a 12-species mixture plus fuel."""
    for e in range(5):
        out[e] = 0.0
        for j in range(N_PRODUCTS):
            out[e] += ELEMENT_MATRIX[j, e] * moles[j]
    for e in range(4):
        out[e] += fuel_atoms[e] * fuel_moles


@njit
def total_moles_from_fractions(b, x):
    """N such that N sum_j a_ij x_j = b_i, from the total atom count (robust to a missing element)."""
    atoms_per_mole = 0.0
    atoms = 0.0
    for e in range(5):
        atoms += b[e]
        for j in range(N_PRODUCTS):
            atoms_per_mole += ELEMENT_MATRIX[j, e] * x[j]
    return atoms / atoms_per_mole

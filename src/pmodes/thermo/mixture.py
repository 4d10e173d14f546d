"""Python-level ideal-gas mixture properties (wrapping the NASA-7 kernels of :mod:`pmodes.thermo.nasa7`)."""

from __future__ import annotations

import numpy as np

from pmodes.thermo import nasa7
from pmodes.thermo.equilibrium import P_MAX_PA, P_MIN_PA, _check_number
from pmodes.thermo.species import I_FUEL, N_TABLE_SPECIES, SPECIES, species_molar_mass, species_table

_TABLE_NO_FUEL = species_table(None)
_M_NO_FUEL = species_molar_mass(None)


def mixture_properties(T_K, p_Pa, mole_fractions, fuel=None) -> dict:
    """Frozen ideal-gas mixture properties at T and p.

    Parameters
    ----------
    T_K : float
        Temperature [K], 200-3500 (range of the NASA-7 fits).
    p_Pa : float
        Pressure [Pa] (enters the entropy only).
    mole_fractions : mapping
        Species name (:data:`SPECIES`, or ``"fuel"`` / the fuel's name) -> amount (normalised here).
    fuel : Fuel, optional
        Needed when the mixture contains fuel vapour.

    Returns
    -------
    dict
        ``cp_J_per_mol_K, cp_J_per_kg_K, h_J_per_mol, h_J_per_kg, u_J_per_mol, u_J_per_kg, s_J_per_mol_K,
        s_J_per_kg_K, gamma, R_J_per_kg_K, molar_mass_kg_per_mol`` (h and u include formation enthalpies).
    """
    T = _check_number("T_K", T_K, 200.0, 3500.0)
    p = _check_number("p_Pa", p_Pa, P_MIN_PA, P_MAX_PA)
    n = np.zeros(N_TABLE_SPECIES)
    for name, value in dict(mole_fractions).items():
        if name in SPECIES:
            k = SPECIES.index(name)
        elif fuel is not None and name in ("fuel", fuel.name):
            k = I_FUEL
        else:
            raise ValueError(f"mole_fractions: unknown species {name!r} (value {value!r})")
        n[k] = _check_number(f"mole_fractions[{name!r}]", value, 0.0, 1e300)
    if not n.sum() > 0.0:
        raise ValueError(f"mole_fractions: at least one amount must be positive, got {dict(mole_fractions)!r}")
    table = _TABLE_NO_FUEL if fuel is None else species_table(fuel)
    M_j = _M_NO_FUEL if fuel is None else species_molar_mass(fuel)
    M = nasa7.mix_molar_mass_kg_per_mol(M_j, n)
    cp = nasa7.mix_cp_J_per_mol_K(table, n, T)
    h = nasa7.mix_h_J_per_mol(table, n, T)
    u = nasa7.mix_u_J_per_mol(table, n, T)
    s = nasa7.mix_s_J_per_mol_K(table, n, T, p)
    return {
        "cp_J_per_mol_K": cp,
        "cp_J_per_kg_K": cp / M,
        "h_J_per_mol": h,
        "h_J_per_kg": h / M,
        "u_J_per_mol": u,
        "u_J_per_kg": u / M,
        "s_J_per_mol_K": s,
        "s_J_per_kg_K": s / M,
        "gamma": nasa7.mix_gamma(table, n, T),
        "R_J_per_kg_K": nasa7.mix_R_J_per_kg_K(M_j, n),
        "molar_mass_kg_per_mol": M,
    }

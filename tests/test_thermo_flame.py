"""Adiabatic flame temperature against Cantera (fuel added from pmodes' own NASA-7 data)."""

import itertools

import numpy as np
import pytest

from pmodes.thermo import ISO_OCTANE, ETHANOL, EquilibriumError, adiabatic_flame_temperature, reactant_moles
from pmodes.thermo import nasa7
from pmodes.thermo.flame import adiabatic_flame_temperature_kernel, fuel_element_vector
from pmodes.thermo.equilibrium import new_state
from pmodes.thermo.species import ELEMENT_MATRIX, SPECIES, species_table

FLAME_GRID = list(itertools.product((300.0, 700.0), (1e5, 10e5, 80e5), (0.7, 1.0, 1.3), (0.0, 0.1)))


def cantera_flame_T(oracle, fuel, T_u, p, phi, water):
    gas = oracle.with_fuel(fuel)
    n = reactant_moles(fuel, phi, {"H2O": water} if water else None)
    X = {oracle.name(s): v for s, v in zip(SPECIES, n[:12]) if v > 0}
    X["FUEL"] = n[12]
    gas.TPX = T_u, p, X
    gas.equilibrate("HP")
    return gas.T


def test_flame_temperature_matches_cantera_within_5_K(cantera_oracle):
    worst = 0.0
    for T_u, p, phi, water in FLAME_GRID:
        T_b = adiabatic_flame_temperature(T_u, p, ISO_OCTANE, phi, {"H2O": water} if water else None)
        dT = abs(T_b - cantera_flame_T(cantera_oracle, ISO_OCTANE, T_u, p, phi, water))
        assert dT < 5.0, (T_u, p, phi, water, T_b, dT)
        worst = max(worst, dT)
    print(f"worst |T_ad - T_ad,Cantera| = {worst:.3g} K")


def test_ethanol_flame_temperature_matches_cantera(cantera_oracle):
    T_b = adiabatic_flame_temperature(400.0, 20e5, ETHANOL, 0.9)
    assert T_b == pytest.approx(cantera_flame_T(cantera_oracle, ETHANOL, 400.0, 20e5, 0.9, 0.0), abs=5.0)


def test_flame_conserves_enthalpy_and_is_near_2270_K_for_stoichiometric_iso_octane_air():
    table = species_table(ISO_OCTANE)
    n = reactant_moles(ISO_OCTANE, 1.0)
    x = np.zeros(12)
    T_b = adiabatic_flame_temperature_kernel(table, n, 300.0, 101325.0, new_state(), x, fuel_element_vector(ISO_OCTANE))
    assert 2230.0 < T_b < 2310.0  # Turns Table B / Heywood Fig. 3-11 range for iso-octane-air
    b_fuel = fuel_element_vector(ISO_OCTANE)
    atoms = (n[:12] @ ELEMENT_MATRIX + n[12] * b_fuel).sum()
    n_prod = x * atoms / (x @ ELEMENT_MATRIX).sum()
    H_r = nasa7.mix_h_J_per_mol(table, n, 300.0) * n.sum()
    H_p = nasa7.mix_h_J_per_mol(table, np.append(n_prod, 0.0), T_b) * n_prod.sum()
    assert H_p == pytest.approx(H_r, rel=1e-9, abs=1e-3)


def test_flame_temperature_peaks_near_stoichiometric_and_falls_with_water():
    T = [adiabatic_flame_temperature(350.0, 5e5, phi=phi) for phi in (0.7, 1.05, 1.4)]
    assert T[1] > T[0] and T[1] > T[2]
    assert adiabatic_flame_temperature(350.0, 5e5, diluent_mole_fractions={"H2O": 0.1}) < T[1] - 50.0


def test_flame_bad_input_raises_value_error():
    with pytest.raises(ValueError, match="phi.*-1"):
        adiabatic_flame_temperature(300.0, 1e5, phi=-1.0)
    with pytest.raises(ValueError, match="T_K.*nan"):
        adiabatic_flame_temperature(float("nan"), 1e5)
    with pytest.raises(ValueError, match="diluent_mole_fractions"):
        adiabatic_flame_temperature(300.0, 1e5, diluent_mole_fractions={"H2O": 1.5})
    assert issubclass(EquilibriumError, ValueError)

"""Mixture properties against Cantera."""

import numpy as np
import pytest

from pmodes.thermo import ISO_OCTANE, SPECIES, mixture_properties
from pmodes.thermo import nasa7
from pmodes.thermo.species import species_molar_mass, species_table

MIX = {"N2": 0.70, "O2": 0.05, "H2O": 0.11, "CO2": 0.10, "CO": 0.02, "H2": 0.005, "OH": 0.004, "NO": 0.003,
       "H": 0.001, "O": 0.001, "N": 1e-6, "Ar": 0.006}


@pytest.mark.parametrize("T_K, p_Pa", [(300.0, 1e5), (900.0, 2e6), (2400.0, 5e6)])
def test_mixture_properties_match_cantera(cantera_oracle, T_K, p_Pa):
    gas = cantera_oracle.with_fuel(ISO_OCTANE)
    X = {cantera_oracle.name(k): v for k, v in MIX.items()}
    X["FUEL"] = 0.02
    gas.TPX = T_K, p_Pa, X
    props = mixture_properties(T_K, p_Pa, {**MIX, "fuel": 0.02}, fuel=ISO_OCTANE)
    assert props["cp_J_per_kg_K"] == pytest.approx(gas.cp_mass, rel=1e-9)
    assert props["h_J_per_kg"] == pytest.approx(gas.enthalpy_mass, rel=1e-9)
    assert props["u_J_per_kg"] == pytest.approx(gas.int_energy_mass, rel=1e-9)
    assert props["s_J_per_kg_K"] == pytest.approx(gas.entropy_mass, rel=1e-9)
    assert props["gamma"] == pytest.approx(gas.cp_mass / gas.cv_mass, rel=1e-9)
    assert props["molar_mass_kg_per_mol"] == pytest.approx(gas.mean_molecular_weight / 1000, rel=1e-9)
    assert props["R_J_per_kg_K"] == pytest.approx(8314.462618 / gas.mean_molecular_weight, rel=1e-9)


def test_mixture_kernels_are_scale_invariant_and_match_py_func():
    table = species_table(ISO_OCTANE)
    M = species_molar_mass(ISO_OCTANE)
    n = np.array([MIX[s] for s in SPECIES] + [0.02])
    for f in (nasa7.mix_cp_J_per_mol_K, nasa7.mix_h_J_per_mol, nasa7.mix_gamma):
        assert f(table, 7.0 * n, 1200.0) == pytest.approx(f(table, n, 1200.0), rel=1e-13)
        assert f(table, n, 1200.0) == pytest.approx(f.py_func(table, n, 1200.0), rel=1e-13)
    assert nasa7.mix_R_J_per_kg_K(M, 3 * n) == pytest.approx(nasa7.mix_R_J_per_kg_K.py_func(M, n), rel=1e-13)


def test_mixture_properties_bad_input_names_field():
    with pytest.raises(ValueError, match="T_K.*nan"):
        mixture_properties(float("nan"), 1e5, {"N2": 1.0})
    with pytest.raises(ValueError, match="mole_fractions\\['O2'\\].*-0.1"):
        mixture_properties(300.0, 1e5, {"N2": 1.0, "O2": -0.1})
    with pytest.raises(ValueError, match="unknown species 'XY'"):
        mixture_properties(300.0, 1e5, {"XY": 1.0})

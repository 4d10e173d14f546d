"""Species data, constants and fuels of pmodes.thermo."""

import math
import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pmodes.thermo import ETHANOL, ISO_OCTANE, N_DODECANE, Fuel
from pmodes.thermo import nasa7
from pmodes.thermo import species as S
from pmodes.thermo.fuel import lhv_from_nasa7_J_per_kg

ROOT = Path(__file__).resolve().parents[1]


def test_species_order_and_index_constants_match_contract():
    assert S.SPECIES == ("H", "O", "N", "H2", "OH", "CO", "NO", "O2", "H2O", "CO2", "N2", "Ar")
    for name, idx in zip(S.SPECIES, (S.I_H, S.I_O, S.I_N, S.I_H2, S.I_OH, S.I_CO, S.I_NO, S.I_O2, S.I_H2O,
                                     S.I_CO2, S.I_N2, S.I_AR)):
        assert S.SPECIES[idx] == name
    assert S.N_PRODUCT_SPECIES == 12 and S.I_FUEL == 12
    assert S.ELEMENT_MATRIX.shape == (12, 5) and S.PRODUCT_TABLE.shape == (12, 17)
    assert S.species_table(ISO_OCTANE).shape == (13, 17)


def test_dry_air_sums_to_one_with_issue_composition():
    x = S.DRY_AIR_MOLE_FRACTIONS
    assert x.sum() == pytest.approx(1.0, abs=1e-12)
    assert (x[S.I_O2], x[S.I_N2], x[S.I_AR], x[S.I_CO2]) == (0.2095, 0.7809, 0.0093, 0.0003)


def test_embedded_table_equals_extraction_from_gri30():
    ns = runpy.run_path(str(ROOT / "tools" / "extract_nasa7.py"))
    import cantera as ct

    by_name = {s.name.upper(): s for s in ct.Species.list_from_file("gri30.yaml")}
    for j, name in enumerate(ns["PRODUCTS"]):
        np.testing.assert_array_equal(S.PRODUCT_TABLE[j], np.array(ns["row"](by_name[name])))


def test_molar_mass_and_elements_match_cantera(cantera_oracle):
    gas = cantera_oracle.products()
    for j, s in enumerate(S.SPECIES):
        k = gas.species_index(cantera_oracle.name(s))
        assert S.MOLAR_MASS_KG_PER_MOL[j] == pytest.approx(gas.molecular_weights[k] / 1000.0, rel=1e-9)
        for i, e in enumerate(S.ELEMENTS):
            assert S.ELEMENT_MATRIX[j, i] == gas.n_atoms(k, gas.element_index(e))


@pytest.mark.parametrize("T_K", [300.0, 999.0, 1000.0, 1800.0, 3400.0])
def test_species_cp_h_s_match_cantera(cantera_oracle, T_K):
    gas = cantera_oracle.products()
    gas.TP = T_K, S.P_REF_PA
    table = S.species_table(None)
    for j, s in enumerate(S.SPECIES):
        k = gas.species_index(cantera_oracle.name(s))
        assert nasa7.cp_R(table, j, T_K) == pytest.approx(gas.standard_cp_R[k], rel=1e-12)
        assert nasa7.h_RT(table, j, T_K) == pytest.approx(gas.standard_enthalpies_RT[k], rel=1e-12, abs=1e-12)
        assert nasa7.s_R(table, j, T_K) == pytest.approx(gas.standard_entropies_R[k], rel=1e-12)
    g = np.zeros(13)
    nasa7.gibbs_RT_all(table, T_K, g)
    for j, s in enumerate(S.SPECIES):
        k = gas.species_index(cantera_oracle.name(s))
        assert g[j] == pytest.approx(gas.standard_gibbs_RT[k], rel=1e-11, abs=1e-9)


def test_compiled_kernels_agree_with_py_func():
    table = S.species_table(ISO_OCTANE)
    for j in range(13):
        for T in (350.0, 1500.0):
            assert nasa7.cp_R(table, j, T) == pytest.approx(nasa7.cp_R.py_func(table, j, T), rel=1e-14)
            assert nasa7.s_R(table, j, T) == pytest.approx(nasa7.s_R.py_func(table, j, T), rel=1e-14)


def test_pmodes_thermo_does_not_import_cantera():
    code = "import sys, pmodes.thermo, pmodes.thermo.flame; print('cantera' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize(
    "fuel, lhv_MJ_per_kg, afr",
    [(ISO_OCTANE, (44.3, 44.7), (15.0, 15.2)), (ETHANOL, (26.7, 27.9), (8.9, 9.1)), (N_DODECANE, (44.0, 44.6), (14.9, 15.1))],
)
def test_preset_fuels_have_expected_lhv_and_stoichiometric_afr(fuel, lhv_MJ_per_kg, afr):
    assert lhv_MJ_per_kg[0] < fuel.lhv_J_per_kg / 1e6 < lhv_MJ_per_kg[1]
    assert afr[0] < fuel.stoichiometric_afr() < afr[1]


def test_iso_octane_formation_enthalpy_is_minus_224_kJ_per_mol():
    row = np.array(ISO_OCTANE.nasa7).reshape(1, 17)
    h = nasa7.h_RT.py_func(row, 0, 298.15) * S.R_J_PER_MOL_K * 298.15
    assert h == pytest.approx(-224.1e3, abs=0.5e3)


def test_from_lhv_reproduces_lhv_exactly_and_keeps_h_continuous():
    fuel = Fuel.from_lhv("surrogate", 7.0, 13.5, 0.2, 43.4e6)
    assert fuel.lhv_J_per_kg == pytest.approx(43.4e6, rel=1e-12)
    assert lhv_from_nasa7_J_per_kg(fuel.C, fuel.H, fuel.O, fuel.N, fuel.molar_mass_kg_per_mol, fuel.nasa7) == \
        pytest.approx(43.4e6, rel=1e-12)
    row = np.array(fuel.nasa7).reshape(1, 17)
    Tm = row[0, 1]
    for f in (nasa7.h_RT.py_func, nasa7.s_R.py_func, nasa7.cp_R.py_func):
        assert f(row, 0, Tm * (1 - 1e-12)) == pytest.approx(f(row, 0, Tm), rel=1e-9)
    assert nasa7.cp_R.py_func(row, 0, 800.0) > 0


def test_fuel_rejects_nan_and_negative_fields():
    with pytest.raises(ValueError, match="C"):
        Fuel.from_lhv("bad", -1.0, 4.0, 0.0, 50e6)
    with pytest.raises(ValueError, match="lhv_J_per_kg"):
        Fuel.from_lhv("bad", 1.0, 4.0, 0.0, math.nan)

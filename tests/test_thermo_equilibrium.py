"""Equilibrium solver: Cantera oracle, conservation, convergence sweep, reference table, errors, kernels."""

import itertools
import math

import numpy as np
import pytest

from pmodes.thermo import ISO_OCTANE, EquilibriumError, equilibrium
from pmodes.thermo.equilibrium import (
    ERR_ELEMENTS,
    ERR_INPUT,
    FREEZE_TEMPERATURE_K,
    equilibrium_kernel,
    equilibrium_track,
    frozen_or_equilibrium,
    new_state,
)
from pmodes.thermo.flame import fuel_element_vector, reactant_moles
from pmodes.thermo.species import ELEMENT_MATRIX, ELEMENTS, I_CO, I_NO, N_PRODUCT_SPECIES, SPECIES, species_table

TABLE = species_table(None)
ATM = 101325.0


def elements_of(phi, water=0.0, fuel=ISO_OCTANE):
    """Element amounts (C, H, O, N, Ar) of fuel + dry air at phi with a water mole fraction in the charge."""
    n = reactant_moles(fuel, phi, {"H2O": water} if water else None)
    return n[:N_PRODUCT_SPECIES] @ ELEMENT_MATRIX + n[-1] * fuel_element_vector(fuel)


def solve(T_K, p_Pa, b, state=None):
    x = np.zeros(N_PRODUCT_SPECIES)
    st = new_state() if state is None else state
    it = equilibrium_kernel(TABLE, T_K, p_Pa, b, st, x)
    return it, x, st


def element_residual(x, b):
    """Max relative difference of element fractions of x from those of b."""
    a = x @ ELEMENT_MATRIX
    a = a / a.sum()
    bn = b / b.sum()
    mask = bn > 0
    return np.max(np.abs(a[mask] - bn[mask]) / bn[mask])


CANTERA_GRID = list(itertools.product((1500.0, 2000.0, 2500.0, 3000.0), (1e5, 10e5, 80e5), (0.7, 1.0, 1.3), (0.0, 0.1)))


def test_equilibrium_matches_cantera_on_issue_grid(cantera_oracle):
    worst_major = worst_minor = 0.0
    for T, p, phi, water in CANTERA_GRID:
        b = elements_of(phi, water)
        x = np.array([equilibrium(T, p, dict(zip(ELEMENTS, b)))[s] for s in SPECIES])
        x_ct = cantera_oracle.equilibrium(T, p, b)
        rel = np.abs(x - x_ct) / np.where(x_ct > 0, x_ct, 1.0)
        major = x_ct > 1e-2
        minor = (x_ct > 1e-6) & ~major
        assert np.all(rel[major] < 5e-3), (T, p, phi, water, rel)
        assert np.all(rel[minor] < 2e-2), (T, p, phi, water, rel)
        worst_major = max(worst_major, rel[major].max())
        worst_minor = max(worst_minor, rel[minor].max(initial=0.0))
    print(f"worst relative error vs Cantera: majors {worst_major:.2e}, minors {worst_minor:.2e}")


def test_element_conservation_to_1e_10():
    for T, p, phi, water in CANTERA_GRID[::5]:
        b = elements_of(phi, water)
        it, x, _ = solve(T, p, b)
        assert it > 0
        assert element_residual(x, b) < 1e-10
        assert x.sum() == pytest.approx(1.0, abs=1e-14)


def test_convergence_sweep_600_3500_K_0p1_300_bar_phi_0p3_2():
    failures = []
    for T, p_bar, phi in itertools.product((600.0, 900.0, 1300.0, 1800.0, 2400.0, 3000.0, 3500.0),
                                          (0.1, 1.0, 10.0, 100.0, 300.0), (0.3, 0.7, 1.0, 1.4, 2.0)):
        b = elements_of(phi)
        it, x, _ = solve(T, p_bar * 1e5, b)
        if it <= 0 or not np.all(np.isfinite(x)) or element_residual(x, b) > 1e-10:
            failures.append((T, p_bar, phi, it))
    assert failures == []


# docs/physics.md §8 reference values (Olikara-Borman K_p fits, C8H18 + dry air): (phi, T, p_atm, NO_ppm, CO_percent)
REFERENCE = [
    (0.9, 2500.0, 40.0, 6800.0, 0.46),
    (1.0, 2500.0, 40.0, 3200.0, 1.04),
    (1.0, 2700.0, 50.0, 5600.0, 1.8),
    (1.1, 2500.0, 40.0, 900.0, 3.3),
    (1.0, 1800.0, 5.0, 160.0, 0.064),
    (1.1, 1800.0, 5.0, None, 2.8),
    (1.2, 1800.0, 5.0, None, 5.3),
]


@pytest.mark.parametrize("phi, T, p_atm, no_ppm, co_pct", REFERENCE)
def test_reference_table_of_physics_md_section_8(phi, T, p_atm, no_ppm, co_pct):
    # docs/physics.md §14: "table in §8 reproduced within ±5 %" (the table uses older Olikara-Borman K_p fits)
    x = equilibrium(T, p_atm * ATM, dict(zip(ELEMENTS, elements_of(phi))))
    if no_ppm is not None:
        assert x["NO"] * 1e6 == pytest.approx(no_ppm, rel=0.05)
    assert x["CO"] * 100 == pytest.approx(co_pct, rel=0.05)


def test_zero_carbon_and_no_argon_hydrogen_air_converges():
    b = np.array([0.0, 2.0, 1.2, 4.0, 0.0])
    it, x, st = solve(2200.0, 5e5, b)
    assert it > 0 and x[I_CO] == 0.0 and x[SPECIES.index("CO2")] == 0.0 and x[SPECIES.index("Ar")] == 0.0
    assert math.isnan(st[0]) and math.isnan(st[4])
    assert element_residual(x, b) < 1e-10


def test_element_amount_scale_does_not_change_result():
    b = elements_of(1.0)
    _, x1, _ = solve(2400.0, 3e6, b)
    _, x2, _ = solve(2400.0, 3e6, 1e-6 * b)
    np.testing.assert_allclose(x1, x2, rtol=1e-9, atol=1e-20)


def test_tracking_follows_full_solve_along_a_cycle():
    b = elements_of(0.95, 0.02)
    state = new_state()
    x = np.zeros(N_PRODUCT_SPECIES)
    for k in range(60):
        T = 2600.0 - 15.0 * k
        p = 6e6 - 8e4 * k
        assert equilibrium_track(TABLE, T, p, b, state, x, 2) > 0
        _, x_ref, _ = solve(T, p, b)
        major = x_ref > 1e-6
        np.testing.assert_allclose(x[major], x_ref[major], rtol=1e-4)
        assert element_residual(x, b) < 1e-10


def test_tracking_with_invalid_state_falls_back_to_cold_solve():
    b = elements_of(1.0)
    x = np.zeros(N_PRODUCT_SPECIES)
    st = new_state()
    assert equilibrium_track(TABLE, 2500.0, 4e6, b, st, x, 1) > 0
    _, x_ref, _ = solve(2500.0, 4e6, b)
    np.testing.assert_allclose(x, x_ref, rtol=1e-9, atol=1e-25)
    # a state from a mixture without carbon is not valid for one with carbon
    st_h2 = solve(2500.0, 4e6, np.array([0.0, 2.0, 1.2, 4.0, 0.0]))[2]
    assert equilibrium_track(TABLE, 2500.0, 4e6, b, st_h2, x, 1) > 0
    np.testing.assert_allclose(x, x_ref, rtol=1e-9, atol=1e-25)


def test_frozen_below_freeze_temperature_equals_equilibrium_at_freeze_temperature():
    b = elements_of(1.2)
    x = np.zeros(N_PRODUCT_SPECIES)
    assert frozen_or_equilibrium(TABLE, 900.0, 2e5, b, new_state(), x) > 0
    _, x_freeze, _ = solve(FREEZE_TEMPERATURE_K, 2e5, b)
    _, x_900, _ = solve(900.0, 2e5, b)
    np.testing.assert_allclose(x, x_freeze, rtol=1e-5, atol=1e-14)
    assert abs(x[I_CO] - x_900[I_CO]) > 1e-3  # the freeze really changes the rich-mixture CO


def test_py_func_reference_agrees_with_compiled_kernel():
    b = elements_of(0.8)
    x_py = np.zeros(N_PRODUCT_SPECIES)
    assert equilibrium_kernel.py_func(TABLE, 2100.0, 1e6, b, new_state(), x_py) > 0
    _, x, _ = solve(2100.0, 1e6, b)
    np.testing.assert_allclose(x, x_py, rtol=1e-12, atol=1e-30)


@pytest.mark.parametrize(
    "T, p, elements, pattern",
    [
        (float("nan"), 1e5, {"O": 2.0}, "T_K.*nan"),
        (5000.0, 1e5, {"O": 2.0}, "T_K.*5000"),
        (500.0, 1e5, {"O": 2.0}, "T_K.*500"),
        (2000.0, -1.0, {"O": 2.0}, "p_Pa.*-1"),
        (2000.0, 1e5, {"O": -2.0}, "elements\\['O'\\].*-2"),
        (2000.0, 1e5, {"O": float("nan")}, "elements\\['O'\\].*nan"),
        (2000.0, 1e5, {"S": 1.0}, "unknown element 'S'"),
        (2000.0, 1e5, {"O": 0.0}, "at least one"),
    ],
)
def test_bad_input_raises_value_error_naming_field_and_value(T, p, elements, pattern):
    with pytest.raises(ValueError, match=pattern):
        equilibrium(T, p, elements)


def test_equilibrium_error_names_temperature_pressure_and_elements():
    with pytest.raises(EquilibriumError) as info:
        equilibrium(2000.0, 2e5, {"C": 2.0, "O": 1.0, "N": 4.0})
    msg = str(info.value)
    assert "T = 2000 K" in msg and "p = 200000 Pa" in msg and "C=2" in msg and "O=1" in msg and "N=4" in msg
    assert isinstance(info.value, ValueError)


def test_kernel_returns_negative_code_not_garbage():
    x = np.full(N_PRODUCT_SPECIES, -7.0)
    st = new_state()
    assert equilibrium_kernel(TABLE, 2000.0, 1e5, np.array([2.0, 0.0, 1.0, 0.0, 0.0]), st, x) == ERR_ELEMENTS
    assert equilibrium_kernel(TABLE, math.nan, 1e5, np.array([0.0, 0.0, 1.0, 0.0, 0.0]), st, x) == ERR_INPUT
    assert np.all(x == -7.0)


def test_no_rises_with_temperature_and_falls_with_rich_mixture():
    no = [equilibrium(T, 4e6, dict(zip(ELEMENTS, elements_of(1.0))))["NO"] for T in (1800.0, 2200.0, 2600.0)]
    assert no[0] < no[1] < no[2]
    lean, rich = (solve(2500.0, 4e6, elements_of(phi))[1][I_NO] for phi in (0.9, 1.2))
    assert lean > rich

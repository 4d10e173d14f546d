"""Shared test fixtures: the Cantera oracle (thermo/engine tests) and tiny synthetic data with one torch thread (surrogate tests)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from pmodes.thermo.species import SPECIES

CANTERA_NAMES = tuple("AR" if s == "Ar" else s for s in SPECIES)


def ct_name(species: str) -> str:
    return "AR" if species == "Ar" else species


@functools.lru_cache(maxsize=None)
def cantera_products():
    """gri30.yaml restricted to the 12 product species (the issue's recipe)."""
    import cantera as ct

    return ct.Solution(
        thermo="ideal-gas", species=[s for s in ct.Species.list_from_file("gri30.yaml") if s.name in CANTERA_NAMES]
    )


def cantera_with_fuel(fuel):
    """The 12 product species plus the fuel vapour built from pmodes' own NASA-7 row."""
    import cantera as ct

    row = np.asarray(fuel.nasa7)
    coeffs = np.concatenate([[row[1]], row[10:17], row[3:10]])
    composition = {k: v for k, v in (("C", fuel.C), ("H", fuel.H), ("O", fuel.O), ("N", fuel.N)) if v}
    sp = ct.Species("FUEL", composition)
    sp.thermo = ct.NasaPoly2(row[0], row[2], ct.one_atm, coeffs)
    species = [s for s in ct.Species.list_from_file("gri30.yaml") if s.name in CANTERA_NAMES] + [sp]
    return ct.Solution(thermo="ideal-gas", species=species)


def cantera_equilibrium(T_K, p_Pa, b):
    """Cantera TP equilibrium mole fractions (pmodes species order) for element amounts b (C, H, O, N, Ar)."""
    gas = cantera_products()
    C, H, O, N, Ar = b
    if O >= 2 * C + H / 2:
        X = {"CO2": C, "H2O": H / 2, "O2": (O - 2 * C - H / 2) / 2, "N2": N / 2, "AR": Ar}
    else:
        X = {"CO": C, "H2": H / 2, "O2": (O - C) / 2, "N2": N / 2, "AR": Ar}
    X = {k: v for k, v in X.items() if v > 0}
    gas.TPX = T_K, p_Pa, X
    gas.equilibrate("TP")
    return np.array([gas[ct_name(s)].X[0] for s in SPECIES])


class _Oracle:
    products = staticmethod(cantera_products)
    with_fuel = staticmethod(cantera_with_fuel)
    equilibrium = staticmethod(cantera_equilibrium)
    name = staticmethod(ct_name)


@pytest.fixture(scope="session")
def cantera_oracle():
    """Cantera helpers: ``products()``, ``with_fuel(fuel)``, ``equilibrium(T_K, p_Pa, b)``, ``name(species)``."""
    return _Oracle




def pytest_configure(config):
    try:
        import torch
    except ImportError:  # surrogate tests are skipped without the ml extra
        return
    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def tiny_data():
    """200 training and 50 test points of the synthetic 10 -> 5 map (outputs in the hundreds or more)."""
    from surrogate.synthetic import make_engine_like

    X, y = make_engine_like(250, random_state=0)
    return X[:200], y[:200], X[200:], y[200:]

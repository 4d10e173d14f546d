"""NO formed in burned gas held at fixed T and p: pmodes' Zeldovich update against Cantera (GRI-Mech 3.0).

Cantera's nitrogen chemistry is restricted to the three extended-Zeldovich reactions. With *only* those three
reactions, Cantera's O and OH pool is consumed by NO formation (N + OH -> NO + H has no O-regenerating partner),
so after ~0.1 ms its NO falls behind any model that takes the radicals at equilibrium, as pmodes (and Heywood's
formulation) does: by 1 ms Cantera's strict three-reaction NO is 1.4-3.4x lower. The validation over 0.1-1 ms
therefore keeps GRI's H/O/C radical reactions (none involving N) so that the pool stays equilibrated, and the
strict three-reaction system is compared where its pool is still intact (the first 10 us).
"""

import functools

import numpy as np
import pytest

from pmodes.engine.emissions import zeldovich_rates, zeldovich_step
from pmodes.thermo import equilibrium
from pmodes.thermo.species import SPECIES

ZELDOVICH = {"N + NO <=> N2 + O", "N + O2 <=> NO + O", "N + OH <=> H + NO"}
CANTERA_NAMES = ["AR" if s == "Ar" else s for s in SPECIES]
# stoichiometric iso-octane in dry air, per mole of fuel
ELEMENTS = {"C": 8.0, "H": 18.0, "O": 2 * 12.5 + 2 * 12.5 * 0.0003 / 0.2095, "N": 2 * 12.5 * 0.7809 / 0.2095,
            "Ar": 12.5 * 0.0093 / 0.2095}


@functools.lru_cache(maxsize=2)
def cantera_mechanism(strict: bool):
    import cantera as ct

    species = [s for s in ct.Species.list_from_file("gri30.yaml") if s.name in CANTERA_NAMES]
    reactions = []
    for r in ct.Reaction.list_from_file("gri30.yaml", ct.Solution("gri30.yaml")):
        involved = set(r.reactants) | set(r.products)
        if not involved <= set(CANTERA_NAMES):
            continue
        if r.equation in ZELDOVICH or (not strict and not ({"N", "NO"} & involved)):
            reactions.append(r)
    assert sum(r.equation in ZELDOVICH for r in reactions) == 3
    return species, reactions


def cantera_no_history(T_K, p_Pa, x0, times_s, strict):
    import cantera as ct

    species, reactions = cantera_mechanism(strict)
    gas = ct.Solution(thermo="ideal-gas", kinetics="gas", species=species, reactions=reactions)
    gas.TPX = T_K, p_Pa, {("AR" if k == "Ar" else k): v for k, v in x0.items() if v > 0}
    reactor = ct.IdealGasConstPressureReactor(gas, energy="off", clone=False)
    net = ct.ReactorNet([reactor])
    out = []
    for t in times_s:
        net.advance(t)
        out.append(reactor.phase["NO"].X[0])
    return np.array(out)


def pmodes_no_history(T_K, p_Pa, x_eq, times_s, dt_s=1e-6):
    conc = p_Pa / (8.314462618 * T_K) * 1e-6
    r1, r23, no_e = zeldovich_rates(T_K, p_Pa, x_eq["N"], x_eq["NO"], x_eq["O2"], x_eq["OH"])
    no, t, out = 0.0, 0.0, []
    for t_end in times_s:
        while t < t_end - 1e-12:
            step = min(dt_s, t_end - t)
            no = zeldovich_step(no, r1, r23, no_e, step, 1)
            t += step
        out.append(no / conc)
    return np.array(out)


def no_free_equilibrium(T_K, p_Pa):
    x_eq = equilibrium(T_K, p_Pa, ELEMENTS)
    x0 = dict(x_eq)
    x0["NO"] = 0.0
    x0["N"] = 0.0
    return x_eq, x0


@pytest.mark.parametrize("T_K", [2500.0, 2650.0, 2800.0])
@pytest.mark.parametrize("p_bar", [30.0, 60.0])
def test_zeldovich_no_within_25_percent_of_cantera_from_0_1_to_1_ms(cantera_oracle, T_K, p_bar):
    times = (1e-4, 2e-4, 5e-4, 1e-3)
    x_eq, x0 = no_free_equilibrium(T_K, p_bar * 1e5)
    ours = pmodes_no_history(T_K, p_bar * 1e5, x_eq, times)
    reference = cantera_no_history(T_K, p_bar * 1e5, x0, times, strict=False)
    assert np.all(reference > 1e-6)
    np.testing.assert_allclose(ours, reference, rtol=0.25)


@pytest.mark.parametrize("T_K", [2500.0, 2800.0])
def test_initial_no_formation_rate_matches_cantera_with_only_three_zeldovich_reactions(cantera_oracle, T_K):
    times = (2e-6, 5e-6, 1e-5)
    x_eq, x0 = no_free_equilibrium(T_K, 40e5)
    ours = pmodes_no_history(T_K, 40e5, x_eq, times, dt_s=1e-7)
    reference = cantera_no_history(T_K, 40e5, x0, times, strict=True)
    np.testing.assert_allclose(ours, reference, rtol=0.25)

"""Rate-controlled pollutant kinetics in the burned gas and the crevice HC model.

- NO: extended Zeldovich mechanism (Lavoie, Heywood & Keck 1970; Heywood eq. 11.8) with N, O2, OH, NO at
  their equilibrium values and GRI-Mech 3.0 rate constants. With alpha = [NO]/[NO]_e: d[NO]/dt = 2 R1 (1 - alpha^2) / (1 + alpha R1/(R2 + R3)). Each
  sub-step is backward Euler in alpha, whose positive root is unconditionally stable and monotone
  (docs/physics.md §9).
- CO: CO + OH = CO2 + H and CO + O2 = CO2 + O (Newhall 1969; Heywood §11.3), linear in [CO], so the exact
  exponential relaxation towards [CO]_e is used (docs/physics.md §10). k1 from GRI-Mech 3.0.
- HC: the crevice mass at peak pressure, m_cr = p_max V_cr M_u/(R T_wall), escapes the flame; a fraction
  escapes the cylinder and a fraction of that is oxidised after the flame (docs/physics.md §11).

Concentrations are in mol/cm^3 and rate constants in cm^3/(mol s), as tabulated in the sources.
"""

from __future__ import annotations

import math

from pmodes.jit import njit
from pmodes.thermo.species import R_J_PER_MOL_K

HC_ESCAPE_FRACTION = 0.7
HC_POST_OXIDATION_FRACTION = 0.6
# Fraction of the carbon of post-flame-oxidised crevice gas that stays as CO at exhaust-valve opening.
HC_OXIDATION_CO_YIELD = 0.5


@njit
def molar_concentration_mol_per_cm3(mole_fraction, pressure_pa, temperature_k):
    """[X] = x p/(R T), converted from mol/m^3 to mol/cm^3."""
    return mole_fraction * pressure_pa / (R_J_PER_MOL_K * temperature_k) * 1e-6


@njit
def zeldovich_rates(temperature_k, pressure_pa, x_n, x_no, x_o2, x_oh):
    """Return (R1, R2 + R3, [NO]_e) of the extended Zeldovich mechanism [mol/(cm^3 s), mol/cm^3].

    The one-way equilibrium rates are written with the N-atom-consuming rate constants of GRI-Mech 3.0
    (N + NO = N2 + O: 2.7e13 exp(-355 cal/mol / RT); N + O2 = NO + O: 9.0e9 T exp(-6500 cal/mol / RT);
    N + OH = NO + H: 3.36e13 exp(-385 cal/mol / RT)) at the equilibrium state, where forward and reverse
    rates are equal: R1 = k1f [O]e[N2]e = k1r [NO]e[N]e, R2 = k2r [NO]e[O]e = k2f [N]e[O2]e,
    R3 = k3r [NO]e[H]e = k3f [N]e[OH]e. So no separate equilibrium constants enter (the equilibrium comes
    from the same NASA-7 data), and the rates are those of the mechanism Cantera validates against.
    Heywood's Table 11.1 set gives a k1f about half as large at 2500 K.
    """
    t = temperature_k
    conc = pressure_pa / (R_J_PER_MOL_K * t) * 1e-6
    n_e = x_n * conc
    no_e = x_no * conc
    k1r = 2.7e13 * math.exp(-178.6 / t)
    k2f = 9.0e9 * t * math.exp(-3270.8 / t)
    k3f = 3.36e13 * math.exp(-193.7 / t)
    r1 = k1r * no_e * n_e
    r23 = (k2f * (x_o2 * conc) + k3f * (x_oh * conc)) * n_e
    return r1, r23, no_e


@njit
def zeldovich_step(no_mol_per_cm3, r1, r23, no_eq_mol_per_cm3, dt_s, n_substeps):
    """Advance [NO] over dt with ``n_substeps`` backward-Euler steps in alpha; rates held constant."""
    if no_eq_mol_per_cm3 <= 0.0 or r1 <= 0.0:
        return no_mol_per_cm3
    k = r1 / max(r23, 1e-300)
    alpha = no_mol_per_cm3 / no_eq_mol_per_cm3
    b = dt_s / n_substeps * 2.0 * r1 / no_eq_mol_per_cm3
    for _ in range(n_substeps):
        # (K + b) alpha^2 + (1 - K alpha_n) alpha - (alpha_n + b) = 0, positive root, written to avoid
        # cancellation when the linear coefficient is large and positive.
        qa = k + b
        qb = 1.0 - k * alpha
        qc = -(alpha + b)
        disc = math.sqrt(qb * qb - 4.0 * qa * qc)
        if qb >= 0.0:
            alpha = -2.0 * qc / (qb + disc)
        else:
            alpha = (-qb + disc) / (2.0 * qa)
    return alpha * no_eq_mol_per_cm3


@njit
def co_relaxation_rate_per_s(temperature_k, pressure_pa, x_oh, x_o2):
    """1/tau_CO = k1 [OH]_e + k2 [O2]_e [1/s] (CO + OH -> CO2 + H, CO + O2 -> CO2 + O)."""
    t = temperature_k
    conc = pressure_pa / (R_J_PER_MOL_K * t) * 1e-6
    k1 = 4.76e7 * t**1.228 * math.exp(-35.0 / t)
    k2 = 2.5e12 * math.exp(-24055.0 / t)
    return k1 * x_oh * conc + k2 * x_o2 * conc


@njit
def co_step(co_value, co_eq_value, rate_per_s, dt_s):
    """Exact step of d[CO]/dt = -(1/tau)([CO] - [CO]_e) with constant coefficients (any unit of [CO])."""
    return co_eq_value + (co_value - co_eq_value) * math.exp(-rate_per_s * dt_s)


@njit
def crevice_unburned_fraction(peak_pressure_pa, crevice_volume_m3, wall_temperature_k,
                              unburned_molar_mass_kg_per_mol, charge_mass_kg):
    """Mass fraction of the charge held unburned in crevices at peak pressure."""
    crevice_mass = peak_pressure_pa * crevice_volume_m3 * unburned_molar_mass_kg_per_mol / (
        R_J_PER_MOL_K * wall_temperature_k
    )
    return min(crevice_mass / charge_mass_kg, 0.2)

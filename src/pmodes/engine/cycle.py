"""The closed engine cycle of one operating point, IVC to EVO, crank-angle resolved (DESIGN §3.1): spark
ignition (SI, premixed charge, Wiebe) or compression ignition (CI, diesel; ``combustion_mode`` parameter).

Energy
    The state is the absolute internal energy U of the cylinder gas (formation energies included,
    NASA-7). The first law dU/dtheta = -P dV/dtheta - dQ_w/dtheta is the paper's single-zone equation
    dP/dtheta = (gamma-1)/V (dQ_in - dQ_w)/dtheta - gamma P/V dV/dtheta written without its constant-gamma
    assumption: with gamma(T, composition) varying by 0.1 over a cycle that assumption alone breaks energy
    closure by ~15 %. Burning moves mass from the unburned composition to the equilibrium products at
    constant U, which releases the heat of reaction (dQ_in) with the real, dissociated products; recombination
    during expansion returns the dissociation energy. The mean temperature follows from U by Newton on the
    lumped NASA-7 polynomial, and P = N R T / V. Fixed-step RK4 in crank angle (physics.md §13).
Zones
    Unburned gas is compressed isentropically (real c_p) from the spark-time mean state; the burned-zone
    temperature follows from the volume constraint P V = R [N_u (1-x_b) T_u + N_b x_b T_b] (physics.md §5a).
    Burned-gas elements: the charge is split into ``n_slices`` equal-mass elements, each born at the
    constant-pressure adiabatic flame temperature of the unburned gas when x_b crosses its mid-point,
    then compressed/expanded isentropically and rescaled by one common factor to the energy-consistent
    burned-zone temperature, so early-burned gas stays hotter (Lavoie-Heywood-Keck; Heywood §11.2.3).
Emissions
    NO (extended Zeldovich) and CO (rate-controlled) per element with equilibrium O, O2, N2, OH, H, NO, CO at
    the element temperature, tracked by warm-started Newton; HC from the crevice model; CO2 by carbon balance.

CI mode (``combustion_mode == COMBUSTION_CI``; docs/diesel.md)
    The unburned zone is air + water + residual (no fuel vapour): the injected liquid fuel enters the gas as
    it burns, with its enthalpy at FUEL_INJECTION_TEMPERATURE_K minus its latent heat (the tracked state is
    U - n_f h_inj x_b(theta), whose derivative is the SI right-hand side, so the RK4 and the energy books are
    shared). The ``spark_advance_deg_btdc`` input is the start of injection; combustion starts one
    Hardenberg-Hase delay later (evaluated at the TDC state of a polytropic compression from IVC) and follows
    the double Wiebe with the Watson premixed fraction (:mod:`pmodes.engine.ci_combustion`). The mean burned
    zone holds the whole charge's lean products (complete combustion: no dissociation at the temperatures of a
    lean diesel's mean burned gas). The burned-gas elements are born at the adiabatic flame temperature of a
    stoichiometric diffusion flame (fuel + the share of the charge giving DIFFUSION_FLAME_PHI; Dec, SAE 970873)
    and then mix into the mean burned zone: T_k = T_b + (T_k,isentropic - T_b) w, w = exp(-(theta -
    theta_born)/flame_mixing_deg), which also dilutes their NO and CO (the element mass grows from its
    flame share f0 to its final 1/n_slices of the charge). Soot: Hiroyasu formation from the injected but
    unburned fuel and NSC oxidation (:mod:`pmodes.engine.soot`) at the mean temperature of the elements.
    Chen-Flynn friction (:mod:`pmodes.engine.friction`), Woschni with swirl, exhaust manifold >= the
    turbine ratio x boost, and CI_CREVICE_FUEL_SHARE of the crevice gas as HC.

Kernels take arrays and floats only; :mod:`pmodes.engine.api` turns presets and user input into them.
"""

from __future__ import annotations

import math

import numpy as np
import numba

from pmodes.jit import njit, njit_parallel
from pmodes.engine.ci_combustion import (
    double_wiebe_angle_at_fraction,
    double_wiebe_burned_fraction,
    hardenberg_hase_delay_deg,
    injection_duration_deg,
    tdc_state,
    watson_premixed_fraction,
)
from pmodes.engine.combustion import burn_duration_deg, wiebe_angle_at_fraction, wiebe_burned_fraction
from pmodes.engine.friction import barnes_moss_fmep_bar, chen_flynn_fmep_bar
from pmodes.engine.soot import hiroyasu_formation_kg_per_s, soot_oxidation_rate_per_s, soot_step
from pmodes.engine.emissions import (
    HC_ESCAPE_FRACTION,
    HC_OXIDATION_CO_YIELD,
    HC_POST_OXIDATION_FRACTION,
    co_relaxation_rate_per_s,
    co_step,
    crevice_unburned_fraction,
    zeldovich_rates,
    zeldovich_step,
)
from pmodes.engine.geometry import (
    cylinder_volume_derivative_m3_per_rad,
    cylinder_volume_m3,
    heat_transfer_area_m2,
)
from pmodes.engine.heat_transfer import WOSCHNI_C1_CLOSED, woschni_coefficient_w_per_m2_k
from pmodes.engine.mixture import (
    accumulate_product_coefficients,
    mixture_cp_over_r,
    poly_cp_over_r,
    mixture_u_cv_over_r,
    species_cp_over_r,
    species_u_over_r,
)
from pmodes.thermo.equilibrium import equilibrium_kernel, equilibrium_track_tol, predict_state
from pmodes.thermo.species import (
    DRY_AIR_MOLE_FRACTIONS,
    ELEMENT_MATRIX,
    I_CO,
    I_CO2,
    I_H2O,
    I_N,
    I_NO,
    I_O2,
    I_OH,
    MOLAR_MASS_KG_PER_MOL,
    R_J_PER_MOL_K,
)

T_REF_K = 298.15
DEG = math.pi / 180.0
N_PRODUCTS = 12
I_FUEL = 12
# Below this burned-gas temperature the mean burned composition is frozen (pmodes.thermo freeze temperature).
CHEMISTRY_FREEZE_K = 1600.0
# CO kinetics stop below CO_FREEZE_K: engine-out CO freezes at 1700-1800 K (physics.md §10; the radicals stay
# super-equilibrium below, which the equilibrium-radical rate model cannot represent).
CO_FREEZE_K = 1800.0
# NO chemistry stops below this element temperature (its rates fall by > 1e4 below 2000 K). An element born
# below it (a heavily diluted charge whose flame never reaches 1800 K) still reacts during its birth step,
# so its NO is small but positive, as the surrogate's MAPE needs.
KINETICS_FREEZE_K = 1800.0
# Residual / EGR gas: the products of the fresh charge equilibrated at this temperature and 1 bar,
# which is complete combustion for lean mixtures and the water-gas-shift mix for rich ones.
RESIDUAL_EQUILIBRIUM_K = 1500.0
MIN_BURNED_FRACTION_FOR_RECOVERY = 0.05
# Acceptance tolerances of the warm-started equilibrium tracking (relative element-balance residual after a
# Newton step): the mean burned zone sets the energy, the elements only their radicals for NO and CO.
MEAN_ZONE_TOLERANCE = 1e-5
ELEMENT_TOLERANCE = 1e-4
# Outside combustion (before the spark, and after the burn once the elements are below KINETICS_FREEZE_K) the smooth
# compression and expansion are integrated with this multiple of the crank-angle step.
COARSE_STEP_FACTOR = 2.0
# The step grid lands on the spark angle; a step that ends on it (to round-off) must not ignite the charge,
# or round-off would decide between two ignition states and make the outputs jump with the spark timing.
ANGLE_TOLERANCE_DEG = 1e-7
# An element born exactly at a step end still gets this (negligible) weight, so weighted means stay defined.
MIN_STEP_SHARE = 1e-6
# Exhaust-port heat loss: T_exh = T_w + (T_port - T_w) exp(-NTU), NTU = NTU_rated (mdot_rated/mdot)^0.4.
# A pure h ~ mdot^0.8 film would give 0.2; 0.4 also covers the longer residence and conduction at low flow,
# calibrated to the idle / city / WOT manifold temperatures of physics.md §14.
PORT_NTU_FLOW_EXPONENT = 0.4

# Per-point inputs, one column each (units in the names).
INPUT_FIELDS = (
    "rpm",
    "air_mass_kg",  # trapped dry air per cylinder per cycle
    "fuel_mass_kg",  # trapped fuel per cylinder per cycle
    "specific_humidity_kg_per_kg",  # water vapour per dry air
    "internal_egr_fraction",  # internal EGR from valve timing, mass fraction of fresh charge + EGR
    "inlet_pressure_pa",
    "inlet_temperature_k",
    "spark_advance_deg_btdc",
    "compression_ratio",
    "wall_temperature_k",
    "residual_temperature_k",
    "ambient_pressure_pa",
)
N_INPUTS = len(INPUT_FIELDS)

# Engine, fuel and numerics parameters (one vector per batch).
PARAM_FIELDS = (
    "bore_m",
    "stroke_m",
    "connecting_rod_m",
    "head_area_factor",
    "crevice_volume_fraction",
    "ivc_deg_atdc",
    "evo_deg_atdc",
    "n_cylinders",
    "fuel_molar_mass_kg_per_mol",
    "fuel_lhv_j_per_kg",
    "stoichiometric_afr",
    "fuel_c",
    "fuel_h",
    "fuel_o",
    "fuel_n",
    "flame_phi_m",
    "flame_b_m_m_per_s",
    "flame_b_phi_m_per_s",
    "intake_heating_k",
    "back_pressure_coefficient",  # p_exh - p_amb = k mdot^2 T / p_amb [Pa^2 s^2/(kg^2 K)]
    "rated_exhaust_flow_kg_per_s",
    "port_ntu_rated",
    "port_wall_temperature_k",
    "step_deg",
    "n_slices",
    "chemistry_substeps",
    "friction_factor",
    # compression ignition (ignored by the SI mode; see the "CI mode" section of the module docstring)
    "combustion_mode",  # COMBUSTION_SI or COMBUSTION_CI
    "cetane_number",
    "rail_pressure_pa",
    "injector_holes",
    "injector_hole_diameter_m",
    "injector_discharge_coefficient",
    "fuel_liquid_density_kg_per_m3",
    "fuel_vaporization_j_per_kg",  # latent heat of the injected liquid fuel
    "premixed_duration_deg",
    "diffusion_duration_base_deg",
    "diffusion_duration_per_injection_deg",  # d(diffusion duration)/d(injection duration) [-]
    "flame_mixing_deg",  # e-folding crank angle of the dilution of diffusion-flame gas by excess air
    "soot_formation_coefficient",  # Hiroyasu A_f [1/(s bar^0.5)]
    "turbine_back_pressure_ratio",  # exhaust-manifold pressure >= this x inlet pressure (0: off)
    "swirl_ratio",  # in-cylinder swirl / crank speed; raises Woschni's C1 (physics.md §7); 0 for the SI preset
)
N_PARAMS = len(PARAM_FIELDS)

OUTPUT_FIELDS = (
    "imep_gross_bar",
    "imep_net_bar",
    "pmep_bar",
    "fmep_bar",
    "bmep_bar",
    "gross_indicated_torque_nm",
    "indicated_torque_nm",
    "brake_torque_nm",
    "brake_power_kw",
    "fuel_flow_g_per_s",
    "air_flow_g_per_s",
    "bsfc_g_per_kwh",
    "brake_efficiency",
    "gross_indicated_efficiency",
    "exhaust_temperature_k",
    "exhaust_pressure_pa",
    "evo_temperature_k",
    "evo_pressure_bar",
    "peak_pressure_bar",
    "peak_pressure_angle_deg_atdc",
    "peak_burned_temperature_k",
    "peak_mean_temperature_k",
    "wall_heat_j",
    "wall_heat_fraction",
    "ca10_deg_atdc",
    "ca50_deg_atdc",
    "ca90_deg_atdc",
    "burn_duration_deg",
    "no_ppm",
    "co_ppm",
    "hc_ppm_c1",
    "co2_percent",
    "no_g_per_s",
    "co_g_per_s",
    "hc_g_per_s",
    "co2_g_per_s",
    "equivalence_ratio",
    "residual_fraction",  # total residual (clearance volume + internal EGR), mass fraction of the charge
    "ivc_temperature_k",
    "ivc_pressure_bar",
    "fuel_energy_j",
    "heat_released_j",
    "closed_cycle_work_j",
    "sensible_energy_change_j",
    "energy_closure_error",
    "equilibrium_iterations",  # Newton iterations spent in equilibrium solves (a cost diagnostic)
    "soot_g_per_s",  # engine-out soot (0 for SI)
    "soot_g_per_kwh",  # brake-specific soot (NaN where the brake power is not positive)
    "ignition_delay_deg",  # CI: start of injection -> start of combustion (NaN for SI)
    "premixed_fraction",  # CI: Watson premixed burn fraction beta (NaN for SI)
    "injection_duration_deg",  # CI (NaN for SI)
    "status",
)
N_OUTPUTS = len(OUTPUT_FIELDS)
OUT = {name: i for i, name in enumerate(OUTPUT_FIELDS)}
# Integer column constants for the kernels (numba cannot index a dict global); kept in OUTPUT_FIELDS order,
# checked by tests/test_engine_api.py.
O_IMEP_GROSS_BAR = 0
O_IMEP_NET_BAR = 1
O_PMEP_BAR = 2
O_FMEP_BAR = 3
O_BMEP_BAR = 4
O_GROSS_INDICATED_TORQUE_NM = 5
O_INDICATED_TORQUE_NM = 6
O_BRAKE_TORQUE_NM = 7
O_BRAKE_POWER_KW = 8
O_FUEL_FLOW_G_PER_S = 9
O_AIR_FLOW_G_PER_S = 10
O_BSFC_G_PER_KWH = 11
O_BRAKE_EFFICIENCY = 12
O_GROSS_INDICATED_EFFICIENCY = 13
O_EXHAUST_TEMPERATURE_K = 14
O_EXHAUST_PRESSURE_PA = 15
O_EVO_TEMPERATURE_K = 16
O_EVO_PRESSURE_BAR = 17
O_PEAK_PRESSURE_BAR = 18
O_PEAK_PRESSURE_ANGLE_DEG_ATDC = 19
O_PEAK_BURNED_TEMPERATURE_K = 20
O_PEAK_MEAN_TEMPERATURE_K = 21
O_WALL_HEAT_J = 22
O_WALL_HEAT_FRACTION = 23
O_CA10_DEG_ATDC = 24
O_CA50_DEG_ATDC = 25
O_CA90_DEG_ATDC = 26
O_BURN_DURATION_DEG = 27
O_NO_PPM = 28
O_CO_PPM = 29
O_HC_PPM_C1 = 30
O_CO2_PERCENT = 31
O_NO_G_PER_S = 32
O_CO_G_PER_S = 33
O_HC_G_PER_S = 34
O_CO2_G_PER_S = 35
O_EQUIVALENCE_RATIO = 36
O_RESIDUAL_FRACTION = 37
O_IVC_TEMPERATURE_K = 38
O_IVC_PRESSURE_BAR = 39
O_FUEL_ENERGY_J = 40
O_HEAT_RELEASED_J = 41
O_CLOSED_CYCLE_WORK_J = 42
O_SENSIBLE_ENERGY_CHANGE_J = 43
O_ENERGY_CLOSURE_ERROR = 44
O_EQUILIBRIUM_ITERATIONS = 45
O_SOOT_G_PER_S = 46
O_SOOT_G_PER_KWH = 47
O_IGNITION_DELAY_DEG = 48
O_PREMIXED_FRACTION = 49
O_INJECTION_DURATION_DEG = 50
O_STATUS = 51
PAR = {name: i for i, name in enumerate(PARAM_FIELDS)}
INP = {name: i for i, name in enumerate(INPUT_FIELDS)}

# Crank-angle history recorded by simulate_point when asked (for plots).
TRACE_FIELDS = (
    "theta_deg_atdc",
    "pressure_pa",
    "mean_temperature_k",
    "unburned_temperature_k",
    "burned_temperature_k",
    "burned_fraction",
    "hottest_element_temperature_k",
)
N_TRACE = len(TRACE_FIELDS)

COMBUSTION_SI = 0.0
COMBUSTION_CI = 1.0
# CI: the diffusion flame burns near stoichiometric (Dec's conceptual model, SAE 970873): each burned-gas
# element is born at the adiabatic flame temperature of fuel + the share of the charge that makes this phi.
DIFFUSION_FLAME_PHI = 1.0
# CI: crevice gas is air (the fuel is injected into the bowl); this share of it carries unburned fuel.
CI_CREVICE_FUEL_SHARE = 0.05
# CI: the injected liquid fuel enters at this temperature (common-rail fuel, 330-360 K).
FUEL_INJECTION_TEMPERATURE_K = 340.0

STATUS_OK = 0.0
STATUS_EQUILIBRIUM_FAILED = 1.0
STATUS_TEMPERATURE_FAILED = 2.0

@njit
def _share_above(t_start_k, t_end_k, t_freeze_k):
    """Share of a step spent above ``t_freeze_k`` when T goes linearly from ``t_start_k`` to ``t_end_k``."""
    if t_end_k >= t_freeze_k:
        return 1.0
    if t_start_k <= t_freeze_k:
        return 0.0
    return (t_start_k - t_freeze_k) / (t_start_k - t_end_k)


@njit
def _temperature_from_energy(u_target_over_r, c_low, c_high, t_mid, n_products, fuel_moles, table, t_guess):
    """Invert U(T) of a lumped mixture (product polynomial + fuel vapour) by Newton; NaN on failure."""
    t = t_guess
    for _ in range(30):
        u, cv = mixture_u_cv_over_r(c_low, c_high, t_mid, n_products, table, I_FUEL, fuel_moles, t)
        dt = (u - u_target_over_r) / cv
        if dt > 400.0:
            dt = 400.0
        elif dt < -400.0:
            dt = -400.0
        t -= dt
        if t < 150.0:
            t = 150.0
        if abs(dt) < 1e-7 * t:
            return t
    return math.nan


@njit
def _flame_temperature(table, h_reactants_over_r, b, p_pa, state, x_out, t_guess, t_state):
    """Constant-pressure adiabatic flame temperature of reactants with enthalpy H/R and elements b.

    Secant iteration on f(T) = H_products(T) - H_reactants, with the equilibrium products re-tracked
    (warm state, last solved at ``t_state`` and ``p_pa``) at every iterate; the first slope is the frozen
    c_p. Returns NaN when equilibrium fails.
    """
    t_solved = t_state
    t0 = t_guess
    f0 = 0.0
    slope = 0.0
    t_prev = t_guess
    for iteration in range(20):
        predict_state(table, state, t_solved, p_pa, t0, p_pa, x_out)
        it = equilibrium_track_tol(table, t0, p_pa, b, state, x_out, 2, MEAN_ZONE_TOLERANCE)
        if it < 0:
            return math.nan
        t_solved = t0
        n_total = _total_moles_from_fractions(b, x_out)
        h = 0.0
        cp = 0.0
        for j in range(N_PRODUCTS):
            if x_out[j] > 0.0:
                h += x_out[j] * (species_u_over_r(table, j, t0) + t0)
                cp += x_out[j] * species_cp_over_r(table, j, t0)
        f = n_total * h - h_reactants_over_r
        if iteration == 0:
            slope = n_total * cp
        else:
            if t0 != t_prev:
                secant = (f - f0) / (t0 - t_prev)
                if secant > 0.0:
                    slope = secant
        dt = f / slope
        if dt > 500.0:
            dt = 500.0
        elif dt < -500.0:
            dt = -500.0
        t_prev = t0
        f0 = f
        t0 = min(max(t0 - dt, 1000.0), 3600.0)
        if abs(dt) < 0.05:
            return t0
    return math.nan


@njit
def _reactant_enthalpy_over_r(table, n_all, t):
    """H/R [mol K] of the unburned charge (12 species + fuel) at temperature t."""
    h = 0.0
    for j in range(N_PRODUCTS + 1):
        if n_all[j] != 0.0:
            h += n_all[j] * (species_u_over_r(table, j, t) + t)
    return h


@njit
def _element_amounts(table, moles, fuel_moles, fuel_atoms, out):
    """Atoms of C, H, O, N, Ar [mol] in a 12-species mixture plus fuel."""
    for e in range(5):
        out[e] = 0.0
        for j in range(N_PRODUCTS):
            out[e] += ELEMENT_MATRIX[j, e] * moles[j]
    for e in range(4):
        out[e] += fuel_atoms[e] * fuel_moles


@njit
def _total_moles_from_fractions(b, x):
    """N such that N sum_j a_ij x_j = b_i, from the total atom count (robust to a missing element)."""
    atoms_per_mole = 0.0
    atoms = 0.0
    for e in range(5):
        atoms += b[e]
        for j in range(N_PRODUCTS):
            atoms_per_mole += ELEMENT_MATRIX[j, e] * x[j]
    return atoms / atoms_per_mole


@njit
def _burned_fraction(theta_deg, theta_start_deg, duration_deg, ci, beta, premixed_duration_deg):
    """x_b(theta): the SI Wiebe, or the CI double Wiebe with premixed fraction beta."""
    if ci:
        return double_wiebe_burned_fraction(theta_deg, theta_start_deg, beta, premixed_duration_deg, duration_deg)
    return wiebe_burned_fraction(theta_deg, theta_start_deg, duration_deg)


@njit
def simulate_point(inputs, params, table, out, trace):
    """Simulate one operating point; fill ``out`` (OUTPUT_FIELDS order). Never raises.

    ``trace`` is a (n_steps + 1, N_TRACE) array to record the crank-angle history into (TRACE_FIELDS), or
    an array with zero rows to skip recording.
    """
    for k in range(N_OUTPUTS):
        out[k] = math.nan
    rpm = inputs[0]
    m_air = inputs[1]
    m_fuel = inputs[2]
    omega_h = inputs[3]
    x_egr = inputs[4]
    p_in = inputs[5]
    t_in = inputs[6]
    spark_btdc = inputs[7]
    r_c = inputs[8]
    t_wall = inputs[9]
    t_res = inputs[10]
    p_amb = inputs[11]

    bore = params[0]
    stroke = params[1]
    rod = params[2]
    head_factor = params[3]
    crevice_frac = params[4]
    ivc = params[5]
    evo = params[6]
    n_cyl = params[7]
    mw_fuel = params[8]
    lhv = params[9]
    afr_s = params[10]
    fuel_atoms = params[11:15]
    phi_m = params[15]
    b_m = params[16]
    b_phi = params[17]
    heating = params[18]
    k_bp = params[19]
    rated_flow = params[20]
    port_ntu = params[21]
    t_port_wall = params[22]
    step_nominal = params[23]
    n_slices = int(params[24])
    n_sub = int(params[25])
    friction_factor = params[26]
    ci = params[27] == COMBUSTION_CI
    cetane = params[28]
    rail_pressure = params[29]
    injector_holes = params[30]
    hole_diameter = params[31]
    discharge_coefficient = params[32]
    fuel_density = params[33]
    fuel_latent = params[34]
    premixed_duration = params[35]
    diffusion_base = params[36]
    diffusion_per_injection = params[37]
    mixing_deg = params[38]
    soot_coefficient = params[39]
    turbine_ratio = params[40]
    swirl_ratio = params[41]

    omega_rad_s = 2.0 * math.pi * rpm / 60.0
    mean_piston_speed = 2.0 * stroke * rpm / 60.0
    # Woschni with swirl: C1 = 2.28 + 0.308 v_swirl/S_p, v_swirl = R_s omega B/2, i.e. C1 S_p scaled by this
    swirl_factor = 1.0 + 0.308 * swirl_ratio * math.pi * bore / (2.0 * stroke) / WOSCHNI_C1_CLOSED
    v_d = 0.25 * math.pi * bore * bore * stroke
    v_c = v_d / (r_c - 1.0)
    t_mid = table[0, 1]

    # ---- trapped charge (per cylinder per cycle) --------------------------------------------------
    mw_air = 0.0
    for j in range(N_PRODUCTS):
        mw_air += DRY_AIR_MOLE_FRACTIONS[j] * MOLAR_MASS_KG_PER_MOL[j]
    n_air = m_air / mw_air
    n_fresh = np.zeros(N_PRODUCTS)
    for j in range(N_PRODUCTS):
        n_fresh[j] = DRY_AIR_MOLE_FRACTIONS[j] * n_air
    m_water = omega_h * m_air
    n_fresh[I_H2O] += m_water / MOLAR_MASS_KG_PER_MOL[I_H2O]
    n_f = m_fuel / mw_fuel
    firing = n_f > 0.0
    phi = (m_fuel / m_air) * afr_s
    # fuel vapour in the unburned charge: all of it (SI, premixed) or none (CI: injected, enters as it burns)
    n_f_u = 0.0 if ci else n_f
    # CI: H/R [mol K] of the injected liquid fuel per mole; the gas receives it as the fuel burns
    h_injected_over_r = 0.0
    if ci:
        h_injected_over_r = (species_u_over_r(table, I_FUEL, FUEL_INJECTION_TEMPERATURE_K) + FUEL_INJECTION_TEMPERATURE_K
                             - fuel_latent * mw_fuel / R_J_PER_MOL_K)

    b_fresh = np.zeros(5)
    _element_amounts(table, n_fresh, n_f, fuel_atoms, b_fresh)
    eq_state = np.full(6, np.nan)
    x_work = np.zeros(N_PRODUCTS)
    # residual gas: products of the fresh charge (air itself when motoring). Its mass is the gas left in
    # the clearance volume at exhaust TDC, p_exh V_c M / (R T_res), plus the internal EGR of the valve
    # timing (a mass fraction of fresh charge + EGR), so a higher compression ratio or a lower exhaust-to-
    # inlet pressure ratio traps less residual, as in a real engine (Heywood §6.4).
    m_fresh = m_air + m_water + m_fuel
    x_res_gas = np.zeros(N_PRODUCTS)
    if firing:
        it = equilibrium_kernel(table, RESIDUAL_EQUILIBRIUM_K, 1.0e5, b_fresh, eq_state, x_work)
        if it < 0:
            out[O_STATUS] = STATUS_EQUILIBRIUM_FAILED
            return
        for j in range(N_PRODUCTS):
            x_res_gas[j] = x_work[j]
    else:
        n_fr_tot = 0.0
        for j in range(N_PRODUCTS):
            n_fr_tot += n_fresh[j]
        for j in range(N_PRODUCTS):
            x_res_gas[j] = n_fresh[j] / n_fr_tot
    mw_res = 0.0
    for j in range(N_PRODUCTS):
        mw_res += x_res_gas[j] * MOLAR_MASS_KG_PER_MOL[j]
    flow_estimate = m_fresh * n_cyl * rpm / 120.0
    p_exh_estimate = p_amb + k_bp * flow_estimate * flow_estimate * t_res / p_amb
    if ci:
        p_exh_estimate = max(p_exh_estimate, turbine_ratio * p_in)
    m_clearance = p_exh_estimate * v_c * mw_res / (R_J_PER_MOL_K * t_res)
    m_egr = x_egr / (1.0 - x_egr) * m_fresh
    m_res = m_clearance + m_egr
    x_res = m_res / (m_fresh + m_res)
    n_res = np.zeros(N_PRODUCTS)
    for j in range(N_PRODUCTS):
        n_res[j] = x_res_gas[j] * m_res / mw_res
    n_u = n_fresh + n_res  # unburned-zone product-species moles (fuel kept apart)
    n_u_total = 0.0
    for j in range(N_PRODUCTS):
        n_u_total += n_u[j]
    n_u_total_with_fuel = n_u_total + n_f_u
    m_total = m_fresh + m_res
    b_u = np.zeros(5)
    _element_amounts(table, n_u, n_f, fuel_atoms, b_u)

    # ---- IVC state: enthalpy mixing of fresh charge and residual -------------------------------------
    c_u_low = np.zeros(7)
    c_u_high = np.zeros(7)
    accumulate_product_coefficients(table, n_u, c_u_low, c_u_high)
    t_fresh = t_in + heating
    h_target = 0.0
    for j in range(N_PRODUCTS):
        h_target += n_fresh[j] * (species_u_over_r(table, j, t_fresh) + t_fresh)
        h_target += n_res[j] * (species_u_over_r(table, j, t_res) + t_res)
    h_target += n_f_u * (species_u_over_r(table, I_FUEL, t_fresh) + t_fresh)
    n_all = np.zeros(N_PRODUCTS + 1)
    for j in range(N_PRODUCTS):
        n_all[j] = n_u[j]
    n_all[I_FUEL] = n_f_u
    t_ivc = t_fresh
    for _ in range(30):
        h = n_u_total_with_fuel * t_ivc
        for j in range(N_PRODUCTS + 1):
            if n_all[j] != 0.0:
                h += n_all[j] * species_u_over_r(table, j, t_ivc)
        cp = mixture_cp_over_r(table, n_all, N_PRODUCTS + 1, t_ivc)
        dt = (h - h_target) / cp
        t_ivc -= dt
        if abs(dt) < 1e-9 * t_ivc:
            break
    theta_ivc = ivc * math.pi / 180.0
    v_ivc = cylinder_volume_m3(theta_ivc, bore, stroke, rod, r_c)
    p_ivc = n_u_total_with_fuel * R_J_PER_MOL_K * t_ivc / v_ivc

    # ---- burned-gas state (equilibrium products of the whole charge) ----------------------------------
    n_b_vec = np.zeros(N_PRODUCTS)
    x_b_eq = np.zeros(N_PRODUCTS)
    c_b_low = np.zeros(7)
    c_b_high = np.zeros(7)
    n_b_total = n_u_total  # overwritten at ignition when firing

    # ---- crank-angle grid -------------------------------------------------------------------------------
    n_steps_max = int(math.ceil((evo - ivc) / step_nominal - 1e-9))

    theta_start = -spark_btdc
    duration = math.nan
    ignited = False
    # CI: injection from theta_soi; combustion starts after the Hardenberg-Hase delay, double Wiebe
    theta_soi = theta_start
    delay_deg = math.nan
    beta = math.nan
    injection_deg = math.nan
    f0_element = 1.0  # share of an element's final (diluted) mass present at its birth
    b_elem = b_u  # element amounts of the burned-gas elements (CI: the diffusion-flame mixture)
    h_elem_extra = 0.0
    share = 1.0
    if ci and firing:
        t_tdc, p_tdc = tdc_state(t_ivc, p_ivc, v_ivc, v_c)
        delay_deg = hardenberg_hase_delay_deg(t_tdc, p_tdc * 1e-5, mean_piston_speed, cetane)
        injection_deg = injection_duration_deg(m_fuel, rpm, rail_pressure, injector_holes, hole_diameter,
                                               discharge_coefficient, fuel_density)
        beta = watson_premixed_fraction(phi, delay_deg / (6.0 * rpm) * 1e3)
        theta_start = min(theta_soi + delay_deg, evo - 25.0)
        duration = min(diffusion_base + diffusion_per_injection * injection_deg, evo - 5.0 - theta_start)
        share = min(phi / DIFFUSION_FLAME_PHI, 1.0)
        b_elem = np.zeros(5)
        _element_amounts(table, share * n_u, n_f, fuel_atoms, b_elem)
        h_elem_extra = n_f * h_injected_over_r
        m_u_gas = m_total - m_fuel
        f0_element = (share * m_u_gas + m_fuel) / m_total
    soot_kg = 0.0
    x_seed = np.zeros(N_PRODUCTS)

    # slices
    slice_born = np.zeros(n_slices, dtype=np.bool_)
    slice_reacted = np.zeros(n_slices, dtype=np.bool_)
    # share of the current step an element has existed: < 1 in its birth step, 1 afterwards (kinetics
    # then vary continuously with the crossing angle instead of jumping by a whole step's formation)
    slice_step_share = np.ones(n_slices)
    slice_shape_t = np.zeros(n_slices)  # isentropic history of each element [K]
    slice_t = np.zeros(n_slices)
    slice_no = np.zeros(n_slices)  # mol NO per kg of element
    slice_co = np.zeros(n_slices)  # mol CO per kg
    slice_x = np.zeros((n_slices, N_PRODUCTS))
    slice_state = np.full((n_slices, 6), np.nan)
    slice_mw = np.zeros(n_slices)
    slice_t_solved = np.zeros(n_slices)  # (T, p) of each element's last equilibrium solve
    slice_p_solved = np.zeros(n_slices)
    t_b_solved = 0.0
    p_b_solved = 0.0
    slice_theta_born = np.zeros(n_slices)
    reactants = np.zeros(N_PRODUCTS + 1)
    for j in range(N_PRODUCTS + 1):
        reactants[j] = n_all[j] * share

    # energy state
    u_state, _cv0 = mixture_u_cv_over_r(c_u_low, c_u_high, t_mid, n_u_total, table, I_FUEL, n_f_u, t_ivc)
    u_ivc_abs = u_state * R_J_PER_MOL_K
    t = t_ivc
    p = p_ivc
    t_u = t_ivc
    t_b = t_ivc
    work = 0.0
    wall_heat = 0.0
    p_max = p_ivc
    theta_pmax = ivc
    t_max_mean = t_ivc
    t_max_burned = 0.0
    # Woschni reference state (IVC) and motored pressure exponent
    p_ref = p_ivc
    t_ref = t_ivc
    v_ref = v_ivc
    n_poly = 1.32

    k_u = np.zeros(4)
    k_w = np.zeros(4)
    k_q = np.zeros(4)
    c_low = np.zeros(7)
    c_high = np.zeros(7)
    n_products_mix = n_u_total
    fuel_mix = n_f_u
    n_mix = n_u_total_with_fuel
    v = v_ivc
    dv = 0.0
    area = 0.0
    record = trace.shape[0] > n_steps_max
    if record:
        trace[0, 0] = ivc
        trace[0, 1] = p_ivc
        trace[0, 2] = t_ivc
        trace[0, 3] = t_ivc
        trace[0, 4] = math.nan
        trace[0, 5] = 0.0
        trace[0, 6] = math.nan
    theta_deg = ivc
    step = -1
    n_eq_iter = 0
    while theta_deg < evo - 1e-9:
        step += 1
        # fine steps from 10 deg before the spark while the charge burns or the elements still react
        fine = firing and theta_deg > theta_start - 10.0 and ((not ignited) or theta_deg < theta_start + duration)
        dtheta_deg = step_nominal if fine else COARSE_STEP_FACTOR * step_nominal
        if theta_deg + dtheta_deg > evo - 1e-9:
            dtheta_deg = evo - theta_deg
        elif firing and (not ignited) and theta_deg < theta_start - 10.0 and theta_deg + dtheta_deg > theta_start - 10.0:
            dtheta_deg = theta_start - 10.0 - theta_deg  # land on the start of the fine region
        elif fine and ignited and theta_deg + dtheta_deg > theta_start + duration + 1e-9:
            dtheta_deg = theta_start + duration - theta_deg  # and on its end, so the grid moves smoothly with spark
        dtheta = dtheta_deg * DEG
        dt_s = dtheta / omega_rad_s
        # ignition: the burn duration from the spark-time unburned state
        if firing and (not ignited) and theta_deg + dtheta_deg > theta_start + ANGLE_TOLERANCE_DEG:
            ignited = True
            if not ci:  # SI: the burn duration from the spark-time unburned state
                # water mole fraction of the fresh charge, weighted (physics.md §6)
                x_h2o_fresh = (m_water / MOLAR_MASS_KG_PER_MOL[I_H2O]) / n_u_total_with_fuel
                dilution = x_res + 1.35 * x_h2o_fresh
                duration = burn_duration_deg(rpm, phi, t, p, dilution, phi_m, b_m, b_phi)
            t_u = t
            # products at the adiabatic flame temperature seed the burned-gas elements (SI: of the whole charge;
            # CI: of the diffusion flame)
            t_ad = _flame_temperature(table, _reactant_enthalpy_over_r(table, reactants, t_u) + h_elem_extra, b_elem,
                                      p, eq_state, x_seed, 2500.0, 2500.0)
            t_b_solved = t_ad
            p_b_solved = p
            if not (t_ad > 0.0):
                out[O_STATUS] = STATUS_EQUILIBRIUM_FAILED
                return
            t_b = t_ad
            # the burned zone: the flame products (SI), or the whole charge's lean products (CI: no dissociation
            # at the mean burned-zone temperature of a lean diesel)
            for j in range(N_PRODUCTS):
                x_b_eq[j] = x_res_gas[j] if ci else x_seed[j]
            n_b_total = _total_moles_from_fractions(b_u, x_b_eq)
            for j in range(N_PRODUCTS):
                n_b_vec[j] = n_b_total * x_b_eq[j]
            accumulate_product_coefficients(table, n_b_vec, c_b_low, c_b_high)

        # ---- RK4 on (U, W, Q_w) ------------------------------------------------------------------------
        x_b_start = _burned_fraction(theta_deg, theta_start, duration, ci, beta, premixed_duration) if ignited else 0.0
        burning = ignited and x_b_start > 0.0
        u0 = u_state
        t_stage = t
        for s in range(4):
            if s == 0:
                th = theta_deg
                u_s = u0
            elif s == 1:
                th = theta_deg + 0.5 * dtheta_deg
                u_s = u0 + 0.5 * dtheta * k_u[0]
            elif s == 2:
                u_s = u0 + 0.5 * dtheta * k_u[1]
            else:
                th = theta_deg + dtheta_deg
                u_s = u0 + dtheta * k_u[2]
            if s != 2:  # stages 1 and 2 share the mid-step angle
                th_rad = th * DEG
                x_b = _burned_fraction(th, theta_start, duration, ci, beta, premixed_duration) if ignited else 0.0
                for c in range(7):
                    c_low[c] = (1.0 - x_b) * c_u_low[c] + x_b * c_b_low[c]
                    c_high[c] = (1.0 - x_b) * c_u_high[c] + x_b * c_b_high[c]
                n_products_mix = (1.0 - x_b) * n_u_total + x_b * n_b_total
                fuel_mix = (1.0 - x_b) * n_f_u
                v = cylinder_volume_m3(th_rad, bore, stroke, rod, r_c)
                dv = cylinder_volume_derivative_m3_per_rad(th_rad, bore, stroke, rod)
                area = heat_transfer_area_m2(th_rad, bore, stroke, rod, r_c, head_factor)
                n_mix = n_products_mix + fuel_mix
            t_stage = _temperature_from_energy(u_s + n_f * h_injected_over_r * x_b, c_low, c_high, t_mid, n_products_mix,
                                               fuel_mix, table, t_stage)
            if not (t_stage > 0.0):
                out[O_STATUS] = STATUS_TEMPERATURE_FAILED
                return
            p_s = n_mix * R_J_PER_MOL_K * t_stage / v
            if s != 2:  # Woschni at each distinct stage angle (stage 2 reuses the mid-step value)
                p_mot = p_ref * math.exp(n_poly * math.log(v_ref / v))
                hq = woschni_coefficient_w_per_m2_k(
                    bore, p_s, t_stage, mean_piston_speed * swirl_factor, v_d, t_ref, p_ref, v_ref, p_mot, burning
                ) / omega_rad_s
            q_rate = hq * area * (t_stage - t_wall)  # J/rad
            k_w[s] = p_s * dv
            k_q[s] = q_rate
            k_u[s] = (-p_s * dv - q_rate) / R_J_PER_MOL_K
        u_state = u0 + dtheta / 6.0 * (k_u[0] + 2.0 * k_u[1] + 2.0 * k_u[2] + k_u[3])
        work += dtheta / 6.0 * (k_w[0] + 2.0 * k_w[1] + 2.0 * k_w[2] + k_w[3])
        wall_heat += dtheta / 6.0 * (k_q[0] + 2.0 * k_q[1] + 2.0 * k_q[2] + k_q[3])
        theta_deg = theta_deg + dtheta_deg
        # x_b, mixture coefficients and volume of the last stage are those of the step end
        t_new = _temperature_from_energy(u_state + n_f * h_injected_over_r * x_b, c_low, c_high, t_mid, n_products_mix,
                                         fuel_mix, table, t_stage)
        if not (t_new > 0.0):
            out[O_STATUS] = STATUS_TEMPERATURE_FAILED
            return
        p_new = n_mix * R_J_PER_MOL_K * t_new / v
        # ---- zones ---------------------------------------------------------------------------------------
        if ignited:
            # unburned end gas: isentropic with real c_p (midpoint rule in ln T)
            cp_u = (poly_cp_over_r(c_u_low if t_u < t_mid else c_u_high, t_u)
                    + n_f_u * species_cp_over_r(table, I_FUEL, t_u)) / n_u_total_with_fuel
            t_u_step_start = t_u
            t_u = t_u * math.exp(math.log(p_new / p) / cp_u)
            if x_b > MIN_BURNED_FRACTION_FOR_RECOVERY:
                t_b = (n_mix * t_new - (1.0 - x_b) * n_u_total_with_fuel * t_u) / (x_b * n_b_total)
            else:
                # too little burned mass for the volume constraint: the first gas follows an isentrope
                cp_b = poly_cp_over_r(c_b_low if t_b < t_mid else c_b_high, t_b) / n_b_total
                t_b = t_b * math.exp(math.log(p_new / p) / cp_b)
            # burned-gas elements
            log_pressure_ratio = math.log(p_new / p)
            mean_shape = 0.0
            weight_born = 0.0
            n_born = 0
            for k in range(n_slices):
                if slice_born[k]:
                    # isentropic element: c_p of the burned-zone composition at the element's temperature
                    tt = slice_shape_t[k]
                    cp_k = poly_cp_over_r(c_b_low if tt < t_mid else c_b_high, tt) / n_b_total
                    slice_shape_t[k] *= math.exp(log_pressure_ratio / cp_k)
                elif x_b >= (k + 0.5) / n_slices:
                    slice_born[k] = True
                    if x_b > x_b_start:
                        slice_step_share[k] = min(1.0, max(MIN_STEP_SHARE, (x_b - (k + 0.5) / n_slices) / (x_b - x_b_start)))
                    # born where x_b crossed the element's mid-point inside the step (log-linear p and T_u),
                    # then compressed with the burned gas to the step end: the birth state does not jump
                    # from one step end to the next as the crossing moves
                    # (SI; the CI elements carry their own interpolated birth angle, slice_theta_born)
                    before = 0.0 if ci else 1.0 - slice_step_share[k]
                    p_birth = p * math.exp(before * log_pressure_ratio)
                    t_u_birth = t_u_step_start * (t_u / t_u_step_start) ** before
                    # warm start from the previous element (or the ignition flame for the first one)
                    for q in range(6):
                        slice_state[k, q] = slice_state[k - 1, q] if k > 0 else eq_state[q]
                    t_warm = slice_t_solved[k - 1] if k > 0 else t_b_solved
                    for j in range(N_PRODUCTS):
                        x_work[j] = slice_x[k - 1, j] if k > 0 else x_seed[j]
                    if k > 0:
                        predict_state(table, slice_state[k], t_warm, slice_p_solved[k - 1], t_warm, p_birth, x_work)
                    else:
                        predict_state(table, slice_state[k], t_warm, p_b_solved, t_warm, p_birth, x_work)
                    h_reactants = _reactant_enthalpy_over_r(table, reactants, t_u_birth) + h_elem_extra
                    t_k0 = _flame_temperature(table, h_reactants, b_elem, p_birth, slice_state[k], x_work, t_b, t_warm)
                    slice_theta_born[k] = theta_deg
                    if ci and x_b > x_b_start:
                        # born where x_b crossed the element's mid-point within this step (linear in theta)
                        crossing = ((k + 0.5) / n_slices - x_b_start) / (x_b - x_b_start)
                        slice_theta_born[k] = theta_deg - dtheta_deg * (1.0 - min(max(crossing, 0.0), 1.0))
                    slice_t_solved[k] = t_k0
                    slice_p_solved[k] = p_birth
                    if not (t_k0 > 0.0):
                        out[O_STATUS] = STATUS_EQUILIBRIUM_FAILED
                        return
                    cp_k = poly_cp_over_r(c_b_low if t_k0 < t_mid else c_b_high, t_k0) / n_b_total
                    slice_shape_t[k] = t_k0 * math.exp(math.log(p_new / p_birth) / cp_k)
                    mw = 0.0
                    for j in range(N_PRODUCTS):
                        slice_x[k, j] = x_work[j]
                        mw += x_work[j] * MOLAR_MASS_KG_PER_MOL[j]
                    slice_mw[k] = mw
                    slice_co[k] = x_work[I_CO] / mw * f0_element
                if slice_born[k]:
                    mean_shape += slice_step_share[k] * slice_shape_t[k]
                    weight_born += slice_step_share[k]
                    n_born += 1
            scale = 1.0
            if n_born > 0 and weight_born > 0.0 and x_b > MIN_BURNED_FRACTION_FOR_RECOVERY:
                scale = t_b / (mean_shape / weight_born)
            for k in range(n_slices):
                if not slice_born[k]:
                    continue
                t_prev_k = slice_t[k]
                dilution = 1.0  # the element's present mass over its final mass
                dt_chem = dt_s * slice_step_share[k]  # SI: the share of the step since its birth
                if ci:
                    # diffusion-flame gas mixes into the lean mean burned zone (e-folding mixing_deg); the element
                    # reacts for the part of the step since its birth, at the midpoint of that interval (its
                    # temperature falls fast by mixing, so an end-of-step value would be first order)
                    age_deg = theta_deg - slice_theta_born[k]
                    reacting_deg = min(dtheta_deg, age_deg)
                    dt_chem = reacting_deg * DEG / omega_rad_s
                    w_mix = math.exp(-(age_deg - 0.5 * reacting_deg) / mixing_deg)
                    t_k = t_b + (slice_shape_t[k] - t_b) * w_mix
                    dilution = f0_element + (1.0 - f0_element) * (1.0 - w_mix)
                else:
                    t_k = slice_shape_t[k] * scale
                slice_t[k] = t_k
                if t_k > t_max_burned:
                    t_max_burned = t_k
                no_share = 1.0
                co_share = 1.0 if t_k >= CO_FREEZE_K else 0.0
                if slice_reacted[k]:
                    # the step that cools the element through a freeze temperature reacts for the share of
                    # the step spent above it (linear in T), so freezing does not jump with the step grid
                    no_share = _share_above(t_prev_k, t_k, KINETICS_FREEZE_K)
                    co_share = _share_above(t_prev_k, t_k, CO_FREEZE_K)
                    if no_share <= 0.0:
                        continue
                slice_reacted[k] = True
                predict_state(table, slice_state[k], slice_t_solved[k], slice_p_solved[k], t_k, p_new, slice_x[k])
                it = equilibrium_track_tol(table, t_k, p_new, b_elem, slice_state[k], x_work, 1, ELEMENT_TOLERANCE, False)
                slice_t_solved[k] = t_k
                slice_p_solved[k] = p_new
                n_eq_iter += it
                if it < 0:
                    out[O_STATUS] = STATUS_EQUILIBRIUM_FAILED
                    return
                mw = 0.0
                for j in range(N_PRODUCTS):
                    slice_x[k, j] = x_work[j]
                    mw += x_work[j] * MOLAR_MASS_KG_PER_MOL[j]
                slice_mw[k] = mw
                rho = p_new * mw / (R_J_PER_MOL_K * t_k)  # kg/m^3
                r1, r23, no_eq = zeldovich_rates(t_k, p_new, x_work[I_N], x_work[I_NO], x_work[I_O2], x_work[I_OH])
                # slice_no, slice_co: mol per kg of the element's final mass (local = that / dilution)
                no_conc = slice_no[k] / dilution * rho * 1e-6  # mol/cm^3
                no_conc = zeldovich_step(no_conc, r1, r23, no_eq, dt_chem * no_share, n_sub)
                slice_no[k] = no_conc * dilution / (rho * 1e-6)
                if co_share > 0.0:
                    rate = co_relaxation_rate_per_s(t_k, p_new, x_work[I_OH], x_work[I_O2])
                    slice_co[k] = co_step(slice_co[k] / dilution, x_work[I_CO] / mw, rate, dt_chem * co_share) * dilution
            # the burned zone's composition (for its energy) is the mole-weighted mean of its elements (SI; the CI
            # elements hold the diffusion-flame mixture, so the CI mean zone keeps the lean products)
            if n_born > 0 and not ci:
                total = 0.0
                for j in range(N_PRODUCTS):
                    acc = 0.0
                    for k in range(n_slices):
                        if slice_born[k]:
                            acc += slice_step_share[k] * slice_x[k, j] / slice_mw[k]
                    x_b_eq[j] = acc
                    total += acc
                for j in range(N_PRODUCTS):
                    x_b_eq[j] /= total
                n_b_total = _total_moles_from_fractions(b_u, x_b_eq)
                for j in range(N_PRODUCTS):
                    n_b_vec[j] = n_b_total * x_b_eq[j]
                accumulate_product_coefficients(table, n_b_vec, c_b_low, c_b_high)
            for k in range(n_slices):
                slice_step_share[k] = 1.0
        else:
            t_u = t_new
            t_b = t_new
        if ci and ignited:
            # soot from the injected fuel not yet burned (Hiroyasu), oxidised by the O2 of the lean burned zone
            # (NSC), both at the temperature of the diffusion-flame gas (the elements' mean; the burned zone
            # before the first element is born)
            t_soot = t_b
            n_hot = 0
            t_hot = 0.0
            for k in range(n_slices):
                if slice_born[k]:
                    t_hot += slice_t[k]
                    n_hot += 1
            if n_hot > 0:
                t_soot = t_hot / n_hot
            injected = min(max((theta_deg - theta_soi) / max(injection_deg, 1e-3), 0.0), 1.0)
            vapour = max(injected - x_b, 0.0) * m_fuel
            formation = hiroyasu_formation_kg_per_s(vapour, p_new * 1e-5, t_soot, soot_coefficient)
            oxidation = soot_oxidation_rate_per_s(t_soot, x_b_eq[I_O2] * p_new / 101325.0)
            soot_kg = soot_step(soot_kg, formation, oxidation, dt_s)
        t = t_new
        p = p_new
        if record:
            trace[step + 1, 0] = theta_deg
            trace[step + 1, 1] = p
            trace[step + 1, 2] = t
            trace[step + 1, 3] = t_u
            trace[step + 1, 4] = t_b if (ignited and x_b > 0.0) else math.nan
            trace[step + 1, 5] = x_b
            hottest = math.nan
            for k in range(n_slices):
                if slice_born[k] and not (slice_t[k] <= hottest):
                    hottest = slice_t[k]
            trace[step + 1, 6] = hottest
        if p > p_max:
            p_max = p
            theta_pmax = theta_deg
        if t > t_max_mean:
            t_max_mean = t

    # ---- end of the closed cycle (EVO) ---------------------------------------------------------------------
    x_b_end = 1.0 if ignited else 0.0
    theta_evo = evo * math.pi / 180.0
    v_evo = cylinder_volume_m3(theta_evo, bore, stroke, rod, r_c)
    p_evo = p
    t_evo = t
    n_exh = (1.0 - x_b_end) * n_u_total_with_fuel + x_b_end * n_b_total

    # energy bookkeeping: sensible = absolute - formation (u at 298.15 K)
    u_chem_ivc = n_f * species_u_over_r(table, I_FUEL, T_REF_K)
    u_chem_evo = 0.0
    for j in range(N_PRODUCTS):
        u_j_ref = species_u_over_r(table, j, T_REF_K)
        u_chem_ivc += n_u[j] * u_j_ref
        u_chem_evo += ((1.0 - x_b_end) * n_u[j] + x_b_end * n_b_vec[j]) * u_j_ref
    u_chem_evo += (1.0 - x_b_end) * n_f * species_u_over_r(table, I_FUEL, T_REF_K)  # unburned fuel (either mode)
    u_chem_ivc *= R_J_PER_MOL_K
    u_chem_evo *= R_J_PER_MOL_K
    # CI: the injected fuel's enthalpy (burned and, if any, still unburned) belongs to the cylinder contents
    u_evo_abs = (u_state + n_f * h_injected_over_r) * R_J_PER_MOL_K
    u_ivc_abs += n_f * h_injected_over_r * R_J_PER_MOL_K
    heat_released = u_chem_ivc - u_chem_evo
    sensible_change = (u_evo_abs - u_chem_evo) - (u_ivc_abs - u_chem_ivc)
    fuel_energy = m_fuel * lhv

    # ---- gas exchange, exhaust state -------------------------------------------------------------------
    mass_flow_exh = m_fresh * n_cyl * rpm / 120.0
    gamma_evo = 1.3
    cp_evo = 0.0
    if ignited:
        cp_evo = mixture_cp_over_r(table, n_b_vec, N_PRODUCTS, t_evo)
        n_evo = n_b_total
    else:
        cp_evo = mixture_cp_over_r(table, n_all, N_PRODUCTS + 1, t_evo)
        n_evo = n_u_total_with_fuel
    gamma_evo = cp_evo / (cp_evo - n_evo)
    t_exh = t_evo
    p_exh = p_amb
    for _ in range(3):
        t_bd = t_evo * (min(p_exh / p_evo, 1.0)) ** ((gamma_evo - 1.0) / gamma_evo)
        # ~55 % of the mass leaves during blowdown at the mean of T_EVO and T_bd, the rest is displaced
        t_port = 0.55 * 0.5 * (t_evo + t_bd) + 0.45 * t_bd
        ntu = port_ntu * (rated_flow / max(mass_flow_exh, 1e-6)) ** PORT_NTU_FLOW_EXPONENT
        t_exh = t_port_wall + (t_port - t_port_wall) * math.exp(-ntu)
        p_exh = p_amb + k_bp * mass_flow_exh * mass_flow_exh * t_exh / p_amb
        if ci:
            p_exh = max(p_exh, turbine_ratio * p_in)

    # ---- performance --------------------------------------------------------------------------------------
    theta_bdc = -math.pi
    v_bdc = cylinder_volume_m3(theta_bdc, bore, stroke, rod, r_c)
    # intake BDC -> IVC at the mean of inlet and IVC pressure; EVO -> BDC blowdown as a linear pressure fall
    w_bdc_ivc = 0.5 * (p_in + p_ivc) * (v_ivc - v_bdc)
    w_evo_bdc = 0.5 * (p_evo + p_exh) * (v_bdc - v_evo)
    w_gross = work + w_bdc_ivc + w_evo_bdc
    imep_g = w_gross / v_d
    pmep = p_exh - p_in
    imep_n = imep_g - pmep
    if ci:
        fmep = friction_factor * chen_flynn_fmep_bar(p_max * 1e-5, mean_piston_speed) * 1e5
    else:
        fmep = friction_factor * barnes_moss_fmep_bar(rpm) * 1e5  # Barnes-Moss, Heywood eq. 13.15
    bmep = imep_n - fmep
    v_total = v_d * n_cyl
    torque_i = imep_n * v_total / (4.0 * math.pi)
    torque_b = bmep * v_total / (4.0 * math.pi)
    power_w = torque_b * omega_rad_s
    fuel_flow = m_fuel * n_cyl * rpm / 120.0  # kg/s

    # ---- emissions ---------------------------------------------------------------------------------------------
    no_mol = 0.0
    co_mol = 0.0
    if ignited:
        m_slice = m_total / n_slices
        for k in range(n_slices):
            no_mol += slice_no[k] * m_slice
            co_mol += slice_co[k] * m_slice
    mw_u = (m_total) / n_u_total_with_fuel
    hc_frac = 0.0
    if firing:
        hc_frac = crevice_unburned_fraction(p_max, crevice_frac * v_c, t_wall, mw_u, m_total)
        hc_frac *= HC_ESCAPE_FRACTION * (1.0 - HC_POST_OXIDATION_FRACTION)
        if ci:
            hc_frac *= CI_CREVICE_FUEL_SHARE
    hc_mol_c1 = hc_frac * n_f * fuel_atoms[0]  # unburned fuel carbon escaping, as C1
    # crevice gas oxidised after the flame leaves part of its carbon as CO (Heywood §11.3-11.4)
    if firing:
        oxidised_frac = hc_frac / (1.0 - HC_POST_OXIDATION_FRACTION) * HC_POST_OXIDATION_FRACTION
        co_mol += HC_OXIDATION_CO_YIELD * oxidised_frac * n_f * fuel_atoms[0]
    c_total = b_u[0]
    co2_mol = max(c_total - co_mol - hc_mol_c1, 0.0) if firing else n_u[I_CO2]
    cycles_per_s = n_cyl * rpm / 120.0

    out[O_IMEP_GROSS_BAR] = imep_g * 1e-5
    out[O_IMEP_NET_BAR] = imep_n * 1e-5
    out[O_PMEP_BAR] = pmep * 1e-5
    out[O_FMEP_BAR] = fmep * 1e-5
    out[O_BMEP_BAR] = bmep * 1e-5
    out[O_GROSS_INDICATED_TORQUE_NM] = imep_g * v_total / (4.0 * math.pi)
    out[O_INDICATED_TORQUE_NM] = torque_i
    out[O_BRAKE_TORQUE_NM] = torque_b
    out[O_BRAKE_POWER_KW] = power_w * 1e-3
    out[O_FUEL_FLOW_G_PER_S] = fuel_flow * 1e3
    out[O_AIR_FLOW_G_PER_S] = m_air * cycles_per_s * 1e3
    out[O_BSFC_G_PER_KWH] = fuel_flow * 1e3 * 3600.0 / (power_w * 1e-3) if (power_w > 0.0 and firing) else math.nan
    out[O_BRAKE_EFFICIENCY] = power_w / (fuel_flow * lhv) if firing else math.nan
    out[O_GROSS_INDICATED_EFFICIENCY] = w_gross / fuel_energy if firing else math.nan
    out[O_EXHAUST_TEMPERATURE_K] = t_exh
    out[O_EXHAUST_PRESSURE_PA] = p_exh
    out[O_EVO_TEMPERATURE_K] = t_evo
    out[O_EVO_PRESSURE_BAR] = p_evo * 1e-5
    out[O_PEAK_PRESSURE_BAR] = p_max * 1e-5
    out[O_PEAK_PRESSURE_ANGLE_DEG_ATDC] = theta_pmax
    out[O_PEAK_BURNED_TEMPERATURE_K] = t_max_burned if ignited else math.nan
    out[O_PEAK_MEAN_TEMPERATURE_K] = t_max_mean
    out[O_WALL_HEAT_J] = wall_heat
    out[O_WALL_HEAT_FRACTION] = wall_heat / fuel_energy if firing else math.nan
    if ignited and ci:
        out[O_CA10_DEG_ATDC] = double_wiebe_angle_at_fraction(0.1, theta_start, beta, premixed_duration, duration)
        out[O_CA50_DEG_ATDC] = double_wiebe_angle_at_fraction(0.5, theta_start, beta, premixed_duration, duration)
        out[O_CA90_DEG_ATDC] = double_wiebe_angle_at_fraction(0.9, theta_start, beta, premixed_duration, duration)
        out[O_BURN_DURATION_DEG] = duration
    elif ignited:
        out[O_CA10_DEG_ATDC] = wiebe_angle_at_fraction(0.1, theta_start, duration)
        out[O_CA50_DEG_ATDC] = wiebe_angle_at_fraction(0.5, theta_start, duration)
        out[O_CA90_DEG_ATDC] = wiebe_angle_at_fraction(0.9, theta_start, duration)
        out[O_BURN_DURATION_DEG] = duration
    out[O_NO_PPM] = no_mol / n_exh * 1e6
    out[O_CO_PPM] = co_mol / n_exh * 1e6
    out[O_HC_PPM_C1] = hc_mol_c1 / n_exh * 1e6
    out[O_CO2_PERCENT] = co2_mol / n_exh * 100.0
    # mass flows: only the fresh charge leaves; the exhaust composition is that of the whole charge
    exhaust_fraction = m_fresh / m_total
    out[O_NO_G_PER_S] = no_mol * exhaust_fraction * 30.006e-3 * cycles_per_s * 1e3
    out[O_CO_G_PER_S] = co_mol * exhaust_fraction * 28.010e-3 * cycles_per_s * 1e3
    out[O_HC_G_PER_S] = hc_mol_c1 * exhaust_fraction * (mw_fuel / fuel_atoms[0] if fuel_atoms[0] > 0 else 0.0) * cycles_per_s * 1e3
    out[O_CO2_G_PER_S] = co2_mol * exhaust_fraction * 44.009e-3 * cycles_per_s * 1e3
    out[O_EQUIVALENCE_RATIO] = phi
    out[O_RESIDUAL_FRACTION] = x_res
    out[O_IVC_TEMPERATURE_K] = t_ivc
    out[O_IVC_PRESSURE_BAR] = p_ivc * 1e-5
    out[O_FUEL_ENERGY_J] = fuel_energy
    out[O_HEAT_RELEASED_J] = heat_released
    out[O_CLOSED_CYCLE_WORK_J] = work
    out[O_SENSIBLE_ENERGY_CHANGE_J] = sensible_change
    denominator = fuel_energy if firing else max(abs(wall_heat), 1e-12)
    out[O_ENERGY_CLOSURE_ERROR] = (heat_released - work - wall_heat - sensible_change) / denominator
    out[O_EQUILIBRIUM_ITERATIONS] = n_eq_iter
    soot_g_per_s = soot_kg * exhaust_fraction * cycles_per_s * 1e3
    out[O_SOOT_G_PER_S] = soot_g_per_s
    out[O_SOOT_G_PER_KWH] = soot_g_per_s * 3600.0 / (power_w * 1e-3) if (power_w > 0.0 and firing) else math.nan
    out[O_IGNITION_DELAY_DEG] = delay_deg
    out[O_PREMIXED_FRACTION] = beta
    out[O_INJECTION_DURATION_DEG] = injection_deg
    out[O_STATUS] = STATUS_OK


@njit_parallel
def simulate_batch(inputs, params, table, out):
    """Simulate every row of ``inputs`` (n, N_INPUTS) into ``out`` (n, N_OUTPUTS), parallel over points."""
    no_trace = np.zeros((0, N_TRACE))
    for i in numba.prange(inputs.shape[0]):
        simulate_point(inputs[i], params, table, out[i], no_trace)

"""Indicated, pumping, friction and brake performance of the cycle (Heywood ch. 2; docs/physics.md §12).

- Gross indicated work: the closed-cycle integral IVC -> EVO plus the two strokes' shares outside it: intake
  BDC -> IVC at the mean of the inlet and IVC pressures, and EVO -> BDC blowdown as a linear pressure fall
  to the exhaust pressure. IMEP_g = W_g/V_d; PMEP = p_exh - p_in; IMEP_n = IMEP_g - PMEP.
- Friction: SI Barnes-Moss (Heywood eq. 13.15), CI Chen-Flynn at the peak pressure
  (:mod:`pmodes.engine.friction`), both times the engine's friction factor; BMEP = IMEP_n - FMEP.
- Torque T = mep V_total/(4 pi) (four-stroke), brake power T omega, fuel flow m_f n_cyl N/120.
"""

from __future__ import annotations

import math

from pmodes.engine.fields import (
    COMBUSTION_CI,
    INP_INLET_PRESSURE_PA,
    INP_RPM,
    O_AIR_FLOW_G_PER_S,
    O_BMEP_BAR,
    O_BRAKE_EFFICIENCY,
    O_BRAKE_POWER_KW,
    O_BRAKE_TORQUE_NM,
    O_BSFC_G_PER_KWH,
    O_FMEP_BAR,
    O_FUEL_FLOW_G_PER_S,
    O_GROSS_INDICATED_EFFICIENCY,
    O_GROSS_INDICATED_TORQUE_NM,
    O_IMEP_GROSS_BAR,
    O_IMEP_NET_BAR,
    O_INDICATED_TORQUE_NM,
    O_PMEP_BAR,
    PAR_COMBUSTION_MODE,
    PAR_EVO_DEG_ATDC,
    PAR_FRICTION_FACTOR,
    PAR_FUEL_LHV_J_PER_KG,
    PAR_N_CYLINDERS,
)
from pmodes.engine.friction import barnes_moss_fmep_bar, chen_flynn_fmep_bar
from pmodes.engine.geometry import cylinder_volume_m3
from pmodes.jit import njit, njit_inline


@njit_inline
def si_fmep_pa(params, rpm):
    """Barnes-Moss friction (Heywood eq. 13.15) x the friction factor [Pa]."""
    return params[PAR_FRICTION_FACTOR] * barnes_moss_fmep_bar(rpm) * 1e5


@njit_inline
def ci_fmep_pa(params, cylinder, p_max_pa):
    """Chen-Flynn friction at the peak pressure x the friction factor [Pa]."""
    return params[PAR_FRICTION_FACTOR] * chen_flynn_fmep_bar(p_max_pa * 1e-5, cylinder.mean_piston_speed_m_per_s) * 1e5


@njit_inline
def performance(out, inputs, params, cylinder, fresh, charge, cycle, p_exh):
    """Write the mep, torque, power, flow and efficiency outputs; return the brake power [W]."""
    rpm = inputs[INP_RPM]
    p_in = inputs[INP_INLET_PRESSURE_PA]
    n_cyl = params[PAR_N_CYLINDERS]
    lhv = params[PAR_FUEL_LHV_J_PER_KG]
    bore = cylinder.bore_m
    stroke = cylinder.stroke_m
    rod = cylinder.rod_m
    r_c = cylinder.compression_ratio
    v_d = cylinder.displaced_m3
    p_evo = cycle.p_evo
    theta_evo = params[PAR_EVO_DEG_ATDC] * math.pi / 180.0
    v_evo = cylinder_volume_m3(theta_evo, bore, stroke, rod, r_c)
    theta_bdc = -math.pi
    v_bdc = cylinder_volume_m3(theta_bdc, bore, stroke, rod, r_c)
    # intake BDC -> IVC at the mean of inlet and IVC pressure; EVO -> BDC blowdown as a linear pressure fall
    w_bdc_ivc = 0.5 * (p_in + charge.p_ivc) * (charge.v_ivc - v_bdc)
    w_evo_bdc = 0.5 * (p_evo + p_exh) * (v_bdc - v_evo)
    w_gross = cycle.work + w_bdc_ivc + w_evo_bdc
    imep_g = w_gross / v_d
    pmep = p_exh - p_in
    imep_n = imep_g - pmep
    if params[PAR_COMBUSTION_MODE] == COMBUSTION_CI:
        fmep = ci_fmep_pa(params, cylinder, cycle.p_max)
    else:
        fmep = si_fmep_pa(params, rpm)
    bmep = imep_n - fmep
    v_total = v_d * n_cyl
    torque_i = imep_n * v_total / (4.0 * math.pi)
    torque_b = bmep * v_total / (4.0 * math.pi)
    power_w = torque_b * cylinder.omega_rad_s
    fuel_flow = fresh.m_fuel * n_cyl * rpm / 120.0  # kg/s
    cycles_per_s = n_cyl * rpm / 120.0
    firing = fresh.firing
    fuel_energy = fresh.m_fuel * lhv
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
    out[O_AIR_FLOW_G_PER_S] = fresh.m_air * cycles_per_s * 1e3
    out[O_BSFC_G_PER_KWH] = fuel_flow * 1e3 * 3600.0 / (power_w * 1e-3) if (power_w > 0.0 and firing) else math.nan
    out[O_BRAKE_EFFICIENCY] = power_w / (fuel_flow * lhv) if firing else math.nan
    out[O_GROSS_INDICATED_EFFICIENCY] = w_gross / fuel_energy if firing else math.nan
    return power_w

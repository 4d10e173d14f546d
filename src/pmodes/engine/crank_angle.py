"""The closed cycle IVC -> EVO on a crank-angle grid: fixed-step RK4 of the first law (physics.md §13).

- State: the absolute internal energy U of the cylinder gas (formation included, NASA-7), with the piston
  work W and the wall heat Q_w: dU/dtheta = -p dV/dtheta - dQ_w/dtheta. The composition is that of the
  unburned and burned zones mixed by x_b(theta) (:mod:`pmodes.engine.ignition`), so burning at constant U
  releases the heat of reaction. The mean temperature follows from U by Newton on the lumped NASA-7
  polynomial (:func:`temperature_from_energy`), p = N R T/V. CI tracks U - n_f h_inj x_b(theta) (the
  injected liquid fuel enters as it burns), whose derivative is the same right-hand side.
- Wall heat: Woschni (:mod:`pmodes.engine.heat_transfer`) with the IVC reference state and a motored pressure
  p_mot = p_IVC (V_IVC/V)^1.32, evaluated at each distinct stage angle.
- Grid: steps of ``step_deg`` from 10 deg before the start of combustion to its end, COARSE_STEP_FACTOR x
  that outside; the grid lands on both ends of the fine region and on EVO.
- Per step, once ignited: zone temperatures (:mod:`pmodes.engine.zones`), burned-gas elements and their
  kinetics (:mod:`pmodes.engine.elements`), CI soot (:func:`pmodes.engine.soot.cylinder_soot_step`).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from pmodes.engine.elements import ElementStep, advance_elements
from pmodes.engine.fields import (
    PAR_EVO_DEG_ATDC,
    PAR_IVC_DEG_ATDC,
    PAR_SOOT_FORMATION_COEFFICIENT,
    PAR_STEP_DEG,
    STATUS_EQUILIBRIUM_FAILED,
    STATUS_OK,
    STATUS_TEMPERATURE_FAILED,
    TR_BURNED_FRACTION,
    TR_BURNED_TEMPERATURE_K,
    TR_HOTTEST_ELEMENT_TEMPERATURE_K,
    TR_MEAN_TEMPERATURE_K,
    TR_PRESSURE_PA,
    TR_THETA_DEG_ATDC,
    TR_UNBURNED_TEMPERATURE_K,
)
from pmodes.engine.geometry import cylinder_volume_derivative_m3_per_rad, cylinder_volume_m3, heat_transfer_area_m2
from pmodes.engine.heat_transfer import woschni_coefficient_w_per_m2_k
from pmodes.engine.ignition import burned_fraction, injected_fraction, si_burn_duration_deg
from pmodes.engine.mixture import COL_T_MID, mixture_u_cv_over_r
from pmodes.engine.soot import cylinder_soot_step
from pmodes.engine.zones import ignite_burned_zone, zone_temperatures
from pmodes.jit import njit
from pmodes.thermo.species import I_FUEL, I_O2, R_J_PER_MOL_K

DEG = math.pi / 180.0
# Outside combustion (before the spark, and after the burn once the elements are below KINETICS_FREEZE_K) the smooth
# compression and expansion are integrated with this multiple of the crank-angle step.
COARSE_STEP_FACTOR = 2.0
# The step grid lands on the spark angle; a step that ends on it (to round-off) must not ignite the charge,
# or round-off would decide between two ignition states and make the outputs jump with the spark timing.
ANGLE_TOLERANCE_DEG = 1e-7
# Woschni's motored pressure: a polytropic compression from the IVC reference state with this exponent.
MOTORED_POLYTROPIC_EXPONENT = 1.32

Rk4Scratch = namedtuple("Rk4Scratch", ("c_low", "c_high", "k_u", "k_w", "k_q"))

ClosedCycle = namedtuple("ClosedCycle", (
    "status",
    "u_ivc_over_r",  # absolute U/R [mol K] of the tracked state at IVC and EVO
    "u_evo_over_r",
    "t_evo",
    "p_evo",
    "work",  # closed-cycle piston work [J]
    "wall_heat",  # [J]
    "p_max",
    "theta_pmax",
    "t_max_mean",
    "t_max_burned",  # hottest element (0 if none was born)
    "ignited",
    "duration",  # burn duration [deg] (NaN if not ignited)
    "n_b_total",  # burned-zone moles
    "soot_kg",
    "n_eq_iter",  # Newton iterations of the equilibrium solves
))


@njit
def temperature_from_energy(u_target_over_r, c_low, c_high, t_mid, n_products, fuel_moles, table, t_guess):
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
def step_size_deg(theta_deg, evo, step_nominal, firing, ignited, theta_start, duration):
    """Crank-angle step [deg] starting at ``theta_deg``."""
    # fine steps from 10 deg before the spark while the charge burns or the elements still react
    fine = firing and theta_deg > theta_start - 10.0 and ((not ignited) or theta_deg < theta_start + duration)
    dtheta_deg = step_nominal if fine else COARSE_STEP_FACTOR * step_nominal
    if theta_deg + dtheta_deg > evo - 1e-9:
        dtheta_deg = evo - theta_deg
    elif firing and (not ignited) and theta_deg < theta_start - 10.0 and theta_deg + dtheta_deg > theta_start - 10.0:
        dtheta_deg = theta_start - 10.0 - theta_deg  # land on the start of the fine region
    elif fine and ignited and theta_deg + dtheta_deg > theta_start + duration + 1e-9:
        dtheta_deg = theta_start + duration - theta_deg  # and on its end, so the grid moves smoothly with spark
    return dtheta_deg


@njit
def new_rk4_scratch():
    """Work arrays of :func:`rk4_step`, allocated once per point."""
    return Rk4Scratch(c_low=np.zeros(7), c_high=np.zeros(7), k_u=np.zeros(4), k_w=np.zeros(4), k_q=np.zeros(4))


@njit
def rk4_step(table, cylinder, fresh, charge, burn, zone, n_b_total, duration, ignited, burning, theta_deg,
             dtheta_deg, u0, t, scratch):
    """One RK4 step of (U/R, W, Q_w) from ``theta_deg`` at state ``u0`` (mean temperature ``t``).

    Returns (status, U/R, work, wall heat, T, p, x_b, gas moles) at the step end.
    """
    c_low = scratch.c_low
    c_high = scratch.c_high
    k_u = scratch.k_u
    k_w = scratch.k_w
    k_q = scratch.k_q
    c_u_low = charge.c_u_low
    c_u_high = charge.c_u_high
    n_u_total = charge.n_u_total
    n_f_u = fresh.n_f_u
    n_f = fresh.n_f
    h_injected_over_r = fresh.h_injected_over_r
    bore = cylinder.bore_m
    stroke = cylinder.stroke_m
    rod = cylinder.rod_m
    r_c = cylinder.compression_ratio
    omega_rad_s = cylinder.omega_rad_s
    # Woschni reference state (IVC)
    p_ref = charge.p_ivc
    t_ref = charge.t_ivc
    v_ref = charge.v_ivc
    t_mid = table[0, COL_T_MID]
    dtheta = dtheta_deg * DEG
    th = theta_deg
    x_b = 0.0
    n_products_mix = n_u_total
    fuel_mix = n_f_u
    n_mix = n_u_total + n_f_u
    v = v_ref
    dv = 0.0
    area = 0.0
    hq = 0.0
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
            x_b = burned_fraction(th, burn, duration) if ignited else 0.0
            for c in range(7):
                c_low[c] = (1.0 - x_b) * c_u_low[c] + x_b * zone.c_low[c]
                c_high[c] = (1.0 - x_b) * c_u_high[c] + x_b * zone.c_high[c]
            n_products_mix = (1.0 - x_b) * n_u_total + x_b * n_b_total
            fuel_mix = (1.0 - x_b) * n_f_u
            v = cylinder_volume_m3(th_rad, bore, stroke, rod, r_c)
            dv = cylinder_volume_derivative_m3_per_rad(th_rad, bore, stroke, rod)
            area = heat_transfer_area_m2(th_rad, bore, stroke, rod, r_c, cylinder.head_area_factor)
            n_mix = n_products_mix + fuel_mix
        t_stage = temperature_from_energy(u_s + n_f * h_injected_over_r * x_b, c_low, c_high, t_mid, n_products_mix,
                                          fuel_mix, table, t_stage)
        if not (t_stage > 0.0):
            return STATUS_TEMPERATURE_FAILED, u0, 0.0, 0.0, t_stage, math.nan, x_b, n_mix
        p_s = n_mix * R_J_PER_MOL_K * t_stage / v
        if s != 2:  # Woschni at each distinct stage angle (stage 2 reuses the mid-step value)
            p_mot = p_ref * math.exp(MOTORED_POLYTROPIC_EXPONENT * math.log(v_ref / v))
            hq = woschni_coefficient_w_per_m2_k(
                bore, p_s, t_stage, cylinder.woschni_speed_m_per_s, cylinder.displaced_m3, t_ref, p_ref, v_ref,
                p_mot, burning,
            ) / omega_rad_s
        q_rate = hq * area * (t_stage - cylinder.wall_temperature_k)  # J/rad
        k_w[s] = p_s * dv
        k_q[s] = q_rate
        k_u[s] = (-p_s * dv - q_rate) / R_J_PER_MOL_K
    u_state = u0 + dtheta / 6.0 * (k_u[0] + 2.0 * k_u[1] + 2.0 * k_u[2] + k_u[3])
    d_work = dtheta / 6.0 * (k_w[0] + 2.0 * k_w[1] + 2.0 * k_w[2] + k_w[3])
    d_wall_heat = dtheta / 6.0 * (k_q[0] + 2.0 * k_q[1] + 2.0 * k_q[2] + k_q[3])
    # x_b, mixture coefficients and volume of the last stage are those of the step end
    t_new = temperature_from_energy(u_state + n_f * h_injected_over_r * x_b, c_low, c_high, t_mid, n_products_mix,
                                    fuel_mix, table, t_stage)
    if not (t_new > 0.0):
        return STATUS_TEMPERATURE_FAILED, u_state, d_work, d_wall_heat, t_new, math.nan, x_b, n_mix
    return STATUS_OK, u_state, d_work, d_wall_heat, t_new, n_mix * R_J_PER_MOL_K * t_new / v, x_b, n_mix


@njit
def trace_row(trace, row, theta_deg, p_pa, t_k, t_u_k, t_b_k, x_b, hottest_k):
    """Record one crank-angle row (TRACE_FIELDS)."""
    trace[row, TR_THETA_DEG_ATDC] = theta_deg
    trace[row, TR_PRESSURE_PA] = p_pa
    trace[row, TR_MEAN_TEMPERATURE_K] = t_k
    trace[row, TR_UNBURNED_TEMPERATURE_K] = t_u_k
    trace[row, TR_BURNED_TEMPERATURE_K] = t_b_k
    trace[row, TR_BURNED_FRACTION] = x_b
    trace[row, TR_HOTTEST_ELEMENT_TEMPERATURE_K] = hottest_k


@njit
def hottest_element_k(born, t_elements_k):
    """Temperature of the hottest born element (NaN if none)."""
    hottest = math.nan
    for k in range(born.shape[0]):
        if born[k] and not (t_elements_k[k] <= hottest):
            hottest = t_elements_k[k]
    return hottest


@njit
def integrate_closed_cycle(inputs, params, table, cylinder, fresh, charge, burn, zone, elements, eq_state, x_work,
                           trace):
    """Integrate IVC -> EVO; return the :data:`ClosedCycle` (status first: the rest is void unless STATUS_OK).

    ``eq_state`` and ``x_work`` hold the residual gas's equilibrium solve (the ignition flame's warm start).
    ``trace``: (n_steps + 1, N_TRACE) to record into (TRACE_FIELDS), or zero rows.
    """
    ivc = params[PAR_IVC_DEG_ATDC]
    evo = params[PAR_EVO_DEG_ATDC]
    step_nominal = params[PAR_STEP_DEG]
    firing = fresh.firing
    scratch = new_rk4_scratch()
    u_ivc, _cv0 = mixture_u_cv_over_r(charge.c_u_low, charge.c_u_high, table[0, COL_T_MID], charge.n_u_total, table,
                                      I_FUEL, fresh.n_f_u, charge.t_ivc)
    u_state = u_ivc
    t = charge.t_ivc
    p = charge.p_ivc
    t_u = t
    t_b = t
    work = 0.0
    wall_heat = 0.0
    p_max = p
    theta_pmax = ivc
    t_max_mean = t
    t_max_burned = 0.0
    ignited = False
    duration = burn.duration
    n_b_total = charge.n_u_total  # set at ignition when firing
    t_b_solved = 0.0  # (T, p) of the ignition flame's equilibrium solve
    p_b_solved = 0.0
    soot_kg = 0.0
    n_eq_iter = 0
    status = STATUS_OK
    record = trace.shape[0] > int(math.ceil((evo - ivc) / step_nominal - 1e-9))
    if record:
        trace_row(trace, 0, ivc, p, t, t, math.nan, 0.0, math.nan)
    theta_deg = ivc
    step = -1
    while theta_deg < evo - 1e-9:
        step += 1
        dtheta_deg = step_size_deg(theta_deg, evo, step_nominal, firing, ignited, burn.theta_start, duration)
        dt_s = dtheta_deg * DEG / cylinder.omega_rad_s
        if firing and (not ignited) and theta_deg + dtheta_deg > burn.theta_start + ANGLE_TOLERANCE_DEG:
            ignited = True
            if not burn.ci:  # SI: the burn duration from the spark-time unburned state
                duration = si_burn_duration_deg(inputs, params, fresh, charge, t, p)
            t_u = t
            # products at the adiabatic flame temperature seed the burned-gas elements (SI: of the whole charge;
            # CI: of the diffusion flame)
            t_b, n_b_total = ignite_burned_zone(table, charge, burn, zone, elements.seed_x, eq_state, t_u, p)
            t_b_solved = t_b
            p_b_solved = p
            if not (t_b > 0.0):
                status = STATUS_EQUILIBRIUM_FAILED
                break
        x_b_start = burned_fraction(theta_deg, burn, duration) if ignited else 0.0
        status, u_state, d_work, d_wall_heat, t_new, p_new, x_b, n_mix = rk4_step(
            table, cylinder, fresh, charge, burn, zone, n_b_total, duration, ignited, ignited and x_b_start > 0.0,
            theta_deg, dtheta_deg, u_state, t, scratch)
        if status != STATUS_OK:
            break
        work += d_work
        wall_heat += d_wall_heat
        theta_deg = theta_deg + dtheta_deg
        if ignited:
            t_u_start = t_u
            t_u, t_b = zone_temperatures(table, fresh, charge, zone, n_b_total, t_u, t_b, p, p_new, t_new, n_mix, x_b)
            step_ends = ElementStep(theta_end_deg=theta_deg, dtheta_deg=dtheta_deg, dt_s=dt_s, p_start_pa=p,
                                    p_end_pa=p_new, t_u_start_k=t_u_start, t_u_end_k=t_u, t_b_k=t_b,
                                    x_b_start=x_b_start, x_b_end=x_b)
            status, t_max_burned, iterations, n_b_total = advance_elements(
                table, params, charge, burn, zone, n_b_total, elements, eq_state, x_work, step_ends, t_b_solved,
                p_b_solved, cylinder.omega_rad_s, t_max_burned)
            n_eq_iter += iterations
            if status != STATUS_OK:
                break
        else:
            t_u = t_new
            t_b = t_new
        if burn.ci and ignited:
            soot_kg = cylinder_soot_step(soot_kg, elements.born, elements.t, t_b, injected_fraction(theta_deg, burn),
                                         x_b, fresh.m_fuel, p_new, zone.x[I_O2],
                                         params[PAR_SOOT_FORMATION_COEFFICIENT], dt_s)
        t = t_new
        p = p_new
        if record:
            trace_row(trace, step + 1, theta_deg, p, t, t_u, t_b if (ignited and x_b > 0.0) else math.nan, x_b,
                      hottest_element_k(elements.born, elements.t))
        if p > p_max:
            p_max = p
            theta_pmax = theta_deg
        if t > t_max_mean:
            t_max_mean = t
    return ClosedCycle(status=status, u_ivc_over_r=u_ivc, u_evo_over_r=u_state, t_evo=t, p_evo=p, work=work,
                       wall_heat=wall_heat, p_max=p_max, theta_pmax=theta_pmax, t_max_mean=t_max_mean,
                       t_max_burned=t_max_burned, ignited=ignited, duration=duration, n_b_total=n_b_total,
                       soot_kg=soot_kg, n_eq_iter=n_eq_iter)

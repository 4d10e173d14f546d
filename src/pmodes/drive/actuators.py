"""The ECU's schedules: boost map, inlet-pressure command, equivalence-ratio target, EGR map, timing limits.

Boost map
    Turbocharged engines reach p_max/p_amb = 1 + (PR_max - 1) r(N) at full load, with r rising linearly
    from 0 at :data:`BOOST_ONSET_RPM` to 1 at :data:`BOOST_FULL_RPM` (turbo lag of the 1 Hz map is not
    modelled). PR_max is sized at calibration to the vehicle's rated power
    (:func:`pmodes.drive.calibration.calibrate`).
Inlet pressure (:func:`inlet_pressure_command`)
    Gasoline: the throttle follows the nominal torque map, p_in between the closed-throttle minimum and the
    full-load p_max(N) (scaled with the ambient pressure); at zero or negative demand the throttle closes to
    the minimum inlet pressure and the engine stays fuelled (paper protocol), unless the fuel is cut.
    Diesel: unthrottled, the load is the fuel; the boost follows the load, limited by the ambient pressure.
Fuel
    m_f = m_a,ECU / AFR_target, AFR_target = AFR_s / phi_target: stoichiometric up to u =
    :data:`ENRICHMENT_START_LOAD`, then enriched linearly to phi = :data:`FULL_LOAD_PHI` at u = 1
    (component protection at full load). The diesel's load is set by the fuel: phi rises linearly from
    :data:`CI_MIN_PHI` at u = 0 (idle-like minimum fuelling, still fuelled) to the smoke limit
    :data:`CI_SMOKE_LIMIT_PHI` at u = 1 (full-load smoke limit of a current diesel, lambda ~ 1.3-1.4).
EGR
    ECU EGR map (cam-phasing internal EGR or external EGR, one lumped dilution): a part-load hump
    x_EGR,ECU = :data:`EXTERNAL_EGR_MAX` 4u(1 - u) with :data:`EXTERNAL_EGR_MAX` = 0.20 (peak at half load,
    zero at closed throttle and at full load), the dethrottling dilution that modern variable-valve-timing
    engines run at part load. The commanded dilution at the engine is the swept internal EGR plus this map
    (:func:`pmodes.engine.api.commanded_dilution`), so the swept value shifts the whole residual level. The
    ECU holds the total below the combustion-stability limit :data:`MAX_TOTAL_DILUTION` = 0.25 by reducing
    its own share first, never the swept internal EGR. The limit follows from the engine core's stability
    criterion (COV of IMEP from the flame-development angle, unstable above 5 %; docs/physics.md §6,
    "Combustion stability"): at the nominal ambient (25 degC, 50 % RH, base spark) the criterion reaches 5 %
    at a commanded dilution of about 0.33 at part load, and at the campaign's hottest, most humid ambient
    (45 degC, 90 % RH, whose water adds ~0.09 of weighted dilution the ECU does not measure) at 0.22-0.27;
    0.25 keeps the nominal engine stable with margin (COV 2-3 % on the nominal schedule, 0.05 + 0.20 at half
    load, which just reaches the limit) and puts the worst ambient at the limit. Swept corners beyond it
    (high swept EGR with heat, humidity, retarded spark) are flagged ``unstable_combustion``, not hidden. The
    diesel has no EGR map (an engine without external EGR); the swept internal EGR still dilutes its charge.
Timing
    Spark (SI) and start of injection (CI) are the map's base timing plus the swept offset
    (:func:`timing_command`); the calibration searches within :data:`SPARK_LIMITS_DEG` and
    :data:`CI_TIMING_LIMITS_DEG`.
Overrun spark (SI)
    In a fuelled second whose torque demand is negative at the closed-throttle pressure, the air path has
    nothing left to take away, so a torque-structure ECU takes the rest through its fast (ignition) path: the
    spark goes to the latest spark of the calibration, :data:`SPARK_LIMITS_DEG` [0] = 10 deg aTDC, plus the
    swept offset (the least torque the fuelled engine gives). At 12 kPa and MBT spark the gross work about
    equals pumping plus friction (gross IMEP 1.33 bar against PMEP 0.89 + FMEP 0.34 bar for the default 2 L
    engine at 970 rpm: +1.6 N m), so the brake torque would sit near zero, positive with a low-friction
    engine; 30-40 deg of retard takes 0.13-0.31 bar of gross IMEP away (-0.6 to -3.3 N m there, engine core),
    i.e. engine braking, and heats the exhaust (+60-85 K). The fuel does not change (the air and the phi target
    do not).
"""

from __future__ import annotations

import numpy as np

from pmodes.drive.maps import MIN_INLET_PRESSURE_PA, EcuMaps
from pmodes.drive.nominal import NOMINAL

__all__ = ["boost_ratio", "inlet_pressure_command", "target_phi", "external_egr", "timing_command",
           "fuelled_overrun"]

ENRICHMENT_START_LOAD = 0.85
FULL_LOAD_PHI = 1.10
EXTERNAL_EGR_MAX = 0.20
# commanded (swept internal + ECU) dilution at the stability limit (COV_IMEP 5 %; module docstring, physics.md §6)
MAX_TOTAL_DILUTION = 0.25
BOOST_ONSET_RPM = 1000.0
BOOST_FULL_RPM = 1800.0
CI_MIN_PHI = 0.08
CI_SMOKE_LIMIT_PHI = 0.75
SPARK_LIMITS_DEG = (-10.0, 55.0)
CI_TIMING_LIMITS_DEG = (-10.0, 25.0)


def boost_ratio(rpm, pr_max):
    """Full-load p_in / p_amb of the boost map (1 for NA when pr_max <= 1)."""
    r = np.clip((np.asarray(rpm, dtype=float) - BOOST_ONSET_RPM) / (BOOST_FULL_RPM - BOOST_ONSET_RPM), 0.0, 1.0)
    return 1.0 + (pr_max - 1.0) * r


def inlet_pressure_command(maps: EcuMaps, rpm, torque_demand_nm, fuel_cutoff, ambient_scale):
    """ECU load and inlet pressure [Pa] for a brake-torque demand (module docstring), as ``(load, p_in)``.

    ``ambient_scale`` is p_amb / p_amb,nom: the full-load inlet pressure (and torque) falls with it.
    """
    load_des = maps.load_for_torque(rpm, torque_demand_nm)
    p_max = maps.max_inlet_pressure(rpm) * ambient_scale
    if maps.combustion == "ci":
        load = np.where(fuel_cutoff, 0.0, load_des)
        p_in = np.minimum(maps.lookup("inlet_pressure_pa", rpm, load) * ambient_scale, p_max)
        return load, p_in
    p_des = maps.lookup("inlet_pressure_pa", rpm, load_des)
    p_in = np.clip(p_des, np.minimum(MIN_INLET_PRESSURE_PA, p_max), p_max)
    p_in = np.where(fuel_cutoff, np.minimum(MIN_INLET_PRESSURE_PA, p_max), p_in)
    return maps.load_for_inlet_pressure(rpm, p_in), p_in


def target_phi(load, combustion="si"):
    """Equivalence-ratio target vs normalised load u (SI: stoichiometric, enrichment near full load; CI: the
    load is the fuel, CI_MIN_PHI at u = 0 to the smoke limit CI_SMOKE_LIMIT_PHI at u = 1)."""
    u = np.asarray(load, dtype=float)
    if combustion == "ci":
        return CI_MIN_PHI + (CI_SMOKE_LIMIT_PHI - CI_MIN_PHI) * np.clip(u, 0.0, 1.0)
    ramp = np.clip((u - ENRICHMENT_START_LOAD) / (1.0 - ENRICHMENT_START_LOAD), 0.0, 1.0)
    return 1.0 + (FULL_LOAD_PHI - 1.0) * ramp


def external_egr(load, internal_egr_fraction=None, combustion="si"):
    """The ECU's EGR map: EXTERNAL_EGR_MAX 4u(1-u), reduced so that the swept internal + ECU EGR stays
    <= MAX_TOTAL_DILUTION (SI); none for the diesel (CI). ``internal_egr_fraction`` None: the nominal one."""
    u = np.asarray(load, dtype=float)
    if combustion == "ci":
        return np.zeros_like(u)
    hump = EXTERNAL_EGR_MAX * np.clip(4.0 * u * (1.0 - u), 0.0, 1.0)
    x_int = NOMINAL.internal_egr_fraction if internal_egr_fraction is None else internal_egr_fraction
    return np.minimum(hump, np.maximum(MAX_TOTAL_DILUTION - x_int, 0.0))


def timing_command(maps: EcuMaps, rpm, load, offset_deg, overrun=None):
    """Spark advance (SI) or start of injection (CI) [deg BTDC]: the base map plus the swept offset, within
    the engine core's limits (SI -30 to 70 deg; CI the calibration range widened by 10 deg late, 15 early).
    SI seconds where ``overrun`` (bool array) is True take the latest spark instead of the map's (module
    docstring, "Overrun spark")."""
    base = maps.lookup("spark_advance_deg_btdc", rpm, load)
    if maps.combustion == "ci":
        low, high = CI_TIMING_LIMITS_DEG
        return np.clip(base + offset_deg, low - 10.0, high + 15.0)
    if overrun is not None:
        base = np.where(overrun, SPARK_LIMITS_DEG[0], base)
    return np.clip(base + offset_deg, -30.0, 70.0)


def fuelled_overrun(torque_demand_nm, fuel_cutoff, load):
    """Seconds of fuelled overrun at closed throttle: negative demand, no fuel cut-off, load 0 (bool array)."""
    demand = np.nan_to_num(np.asarray(torque_demand_nm, dtype=float))
    return (demand < 0.0) & ~np.asarray(fuel_cutoff, dtype=bool) & (np.asarray(load, dtype=float) <= 0.0)

"""Engine control unit of pMODES drive cycles: maps calibrated once per engine at nominal conditions.

The ECU turns (engine speed, brake-torque demand) into the actuator settings of one operating point:
throttle or boost (inlet pressure), air and fuel (AFR target), base spark and external EGR. The maps are
calibrated by running the engine core (:func:`pmodes.engine.simulate`) on a grid at *nominal* conditions
(:data:`NOMINAL`); in a drive cycle the swept parameters (spark offset, gear-ratio scale, ambient
temperature, humidity, internal EGR, compression ratio) then move the engine off this calibration, as in
open-loop operation: the ECU keeps its nominal tables and nominal air estimate.

Grid
    Engine speed :data:`RPM_GRID` (600-6,600 rpm) x normalised load u in [0, 1] (:data:`LOAD_GRID`), with
    inlet pressure p_in = p_min + u (p_max(N) - p_min). p_min = :data:`MIN_INLET_PRESSURE_PA` (closed
    throttle; at this pressure the engine still fires and its gross indicated torque is positive, the
    idle-like minimum fuelling of the paper protocol). p_max(N): naturally aspirated engines
    :data:`WOT_PRESSURE_RATIO` x ambient (air-filter and throttle loss); turbocharged engines a boost map
    p_max/p_amb = 1 + (PR_max - 1) r(N), with r rising linearly from 0 at :data:`BOOST_ONSET_RPM` to 1 at
    :data:`BOOST_FULL_RPM` (turbo lag of the 1 Hz map is not modelled). PR_max is chosen at calibration so
    that the full-load brake power at rated speed equals the vehicle's rated power (``target_power_kw``),
    limited to :data:`MAX_BOOST_PRESSURE_RATIO`. Turbocharged engines use an intercooler: the charge enters
    at T_amb + (1 - eps) dT_c, dT_c = T_amb ((PR)^((gamma-1)/gamma) - 1) / eta_c (eta_c = 0.70, eps = 0.80).
Air (speed-density)
    Trapped dry air per cylinder and cycle m_a = eta_v (1 - x_v) p_in M_air / (R T_in) V_d (1 - x_r) /
    (1 - x_r,nom), with eta_v = :data:`VOLUMETRIC_EFFICIENCY` (``air_mass_for_inlet_pressure`` of the engine
    core), water mole fraction x_v = RH p_sat(T_amb) / p_amb (Magnus, physics.md §2) and residual x_r: more
    internal EGR displaces fresh charge. The ECU computes the same formula with the measured manifold
    pressure and temperature (MAP and MAT sensors) and its own valve timing (it commands the internal EGR),
    but with the nominal humidity (no humidity sensor), so off-nominal humidity shifts the actual AFR; no
    lambda feedback corrects it (open loop). Torque is not re-targeted either: the throttle follows the
    nominal torque map, so spark offset, compression ratio, charge density and dilution change the torque.
Fuel
    m_f = m_a,ECU / AFR_target, AFR_target = AFR_s / phi_target: stoichiometric up to u =
    :data:`ENRICHMENT_START_LOAD`, then enriched linearly to phi = :data:`FULL_LOAD_PHI` at u = 1
    (component protection at full load).
Spark (MBT-seeking)
    The base spark puts the 50 % burn point at :data:`MBT_CA50_DEG_ATDC` = 8 deg aTDC (the usual MBT
    criterion, physics.md §14: maximum torque at CA50 6-12 deg aTDC), found by three secant steps on the
    engine core's CA50 per grid point. Knock is not modelled (no knock-limited retard).
EGR
    ECU EGR map (cam-phasing internal EGR or external EGR, one lumped dilution): a part-load hump
    x_EGR,ECU = :data:`EXTERNAL_EGR_MAX` 4u(1 - u) with :data:`EXTERNAL_EGR_MAX` = 0.20 (peak at half load,
    zero at closed throttle and at full load), the dethrottling dilution that modern variable-valve-timing
    engines run at part load. The residual fraction at the engine is the swept internal EGR plus this map,
    so the swept value shifts the whole residual level. The ECU holds the total below the combustion-stability
    limit :data:`MAX_TOTAL_DILUTION` = 0.25 by reducing its own share (never the swept internal EGR): above
    ~0.3 the flame is too cold to form NO (NO must stay well above zero for the study's MAPE; the nominal
    schedule, 0.05 + 0.20 at half load, just reaches the limit).
Friction
    Brake torque = gross indicated torque - pumping - friction, with the friction of
    :func:`friction_mep_pa`: Barnes-Moss (Heywood 1988 eq. 13.15, the engine core's FMEP) times
    :data:`FRICTION_FACTOR` = 0.55 (0.81 bar at 2,000 rpm, 2.0 bar at 6,000 rpm). Barnes-Moss is the *total* friction of 1980s engines at wide-open throttle,
    i.e. it includes the WOT pumping loop and the engine-driven accessories; the drive model counts pumping
    from the cycle (PMEP) and the accessory load on the vehicle side, and current low-friction engines
    (roller followers, low-viscosity oil, low-tension rings) are well below it. The factor is one global
    technology choice for every engine, not a per-vehicle fit; the engine core's own brake outputs are
    scaled in the engine core itself (``EngineGeometry.friction_factor``, set by :func:`engine_for`).
Torque inversion
    For a demand T at speed N the ECU interpolates the nominal brake-torque rows linearly in N and inverts
    them along u (rows are monotone in u); demands below the row minimum give u = 0 (closed throttle,
    still fuelled), above the maximum u = 1 (full load, torque-limited).

Diesel (compression ignition, ``engine.combustion == "ci"``)
    No throttle: the inlet pressure runs from :data:`CI_MIN_INLET_PRESSURE_RATIO` x ambient at u = 0 (air
    filter and intercooler loss) to the boost map's p_max(N) at u = 1 (boost rises with load, as a
    variable-geometry turbocharger is scheduled). Load is set by the fuel: phi rises linearly from
    :data:`CI_MIN_PHI` at u = 0 (idle-like minimum fuelling, still fuelled) to the smoke limit
    :data:`CI_SMOKE_LIMIT_PHI` at u = 1 (full-load smoke limit of a current diesel, lambda ~ 1.3-1.4). The
    injection timing table (start of injection, deg BTDC) puts the 50 % burn point at
    :data:`CI_CA50_DEG_ATDC`, found by the same secant steps as the SI spark (the start of combustion follows
    the Hardenberg-Hase delay); it is stored in ``EcuMaps.spark_advance_deg_btdc`` (the base timing of either
    engine; :attr:`EcuMaps.injection_timing_deg_btdc` names it). No EGR map (an engine without external EGR);
    the swept internal EGR still dilutes the charge. Friction: Chen-Flynn in the engine core
    (:mod:`pmodes.engine.friction`, constants for current engines, ``friction_factor`` 1).

Cache
    :func:`calibrate` is an ``functools.lru_cache`` keyed by the hashable (engine geometry, fuel, turbo,
    target power, step) tuple. Optionally (default on; ``PMODES_ECU_DISK_CACHE=0`` turns it off) the maps
    are also stored as ``.npz`` under ``$PMODES_CACHE_DIR`` or ``~/.cache/pmodes/ecu``, keyed by a SHA-256 of
    the inputs, the package version and the source of this module and of the engine core; written to a
    temporary file then ``os.replace``-d, so concurrent processes are safe (the last writer wins with
    identical content).
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pmodes.engine import EngineGeometry
from pmodes.engine import simulate as engine_simulate
from pmodes.engine.api import dry_air_molar_mass_kg_per_mol
from pmodes.thermo.fuel import ISO_OCTANE, Fuel
from pmodes.thermo.species import R_J_PER_MOL_K

__all__ = [
    "NOMINAL",
    "EcuMaps",
    "calibrate",
    "saturation_pressure_pa",
    "water_mole_fraction",
    "specific_humidity_kg_per_kg",
    "trapped_air_mass_kg",
    "charge_temperature_k",
]

RPM_GRID = np.array([600.0, 800.0, 1000.0, 1250.0, 1500.0, 2000.0, 2500.0, 3000.0, 3500.0, 4000.0, 5000.0,
                     6000.0, 6600.0])
LOAD_GRID = np.linspace(0.0, 1.0, 9)
MIN_INLET_PRESSURE_PA = 22.0e3
WOT_PRESSURE_RATIO = 0.97
VOLUMETRIC_EFFICIENCY = 0.90
ENRICHMENT_START_LOAD = 0.85
FULL_LOAD_PHI = 1.10
MBT_CA50_DEG_ATDC = 8.0
EXTERNAL_EGR_MAX = 0.20
FRICTION_FACTOR = 0.55
MAX_TOTAL_DILUTION = 0.25
BOOST_ONSET_RPM = 1000.0
BOOST_FULL_RPM = 1800.0
MAX_BOOST_PRESSURE_RATIO = 2.6
COMPRESSOR_EFFICIENCY = 0.70
INTERCOOLER_EFFECTIVENESS = 0.80
# Compression ratios of MY2015-2022 engines (the preset's 10.5 is a generic older design): naturally aspirated
# port/direct-injection engines 11-13.5 (e.g. Toyota M20A 13.0, Hyundai G2.0 12.5, Honda K20C2 10.8), turbocharged
# direct-injection engines 9.5-10.5 (knock margin under boost). Knock itself is not modelled.
NA_COMPRESSION_RATIO = 12.0
TURBO_COMPRESSION_RATIO = 10.0
CALIBRATION_STEP_DEG = 2.0
SPARK_LIMITS_DEG = (-10.0, 55.0)
# Diesel ECU (module docstring, "Diesel").
CI_MIN_PHI = 0.08
CI_SMOKE_LIMIT_PHI = 0.75
CI_CA50_DEG_ATDC = 10.0
CI_TIMING_LIMITS_DEG = (-10.0, 25.0)
CI_MIN_INLET_PRESSURE_RATIO = 0.97
CI_FRICTION_FACTOR = 1.0
# Diesel speed grid: to 5,000 rpm (a passenger-car diesel is rated at ~4,000 rpm, red line ~4,500-5,000).
CI_RPM_GRID = np.array([600.0, 800.0, 1000.0, 1250.0, 1500.0, 2000.0, 2500.0, 3000.0, 3500.0, 4000.0, 4500.0,
                        5000.0])


def _rpm_grid(engine):
    return CI_RPM_GRID if engine.combustion == "ci" else RPM_GRID


@dataclass(frozen=True)
class Nominal:
    """Nominal conditions of the calibration (also the defaults of ``pmodes.drive.DriveSettings``)."""

    ambient_temperature_k: float = 298.15
    relative_humidity: float = 0.5
    ambient_pressure_pa: float = 101325.0
    internal_egr_fraction: float = 0.05
    residual_temperature_k: float = 1000.0


NOMINAL = Nominal()


# ------------------------------------------------------------------------------------------- air state
def saturation_pressure_pa(temperature_k):
    """Water saturation pressure [Pa], Magnus form (Alduchov & Eskridge 1996; physics.md §2)."""
    t_c = np.asarray(temperature_k, dtype=float) - 273.15
    return 610.94 * np.exp(17.625 * t_c / (t_c + 243.04))


def water_mole_fraction(temperature_k, relative_humidity, pressure_pa):
    """x_H2O = RH p_sat(T) / p [-]."""
    return np.asarray(relative_humidity, dtype=float) * saturation_pressure_pa(temperature_k) / np.asarray(
        pressure_pa, dtype=float)


def specific_humidity_kg_per_kg(temperature_k, relative_humidity, pressure_pa):
    """omega = 0.622 p_v / (p - p_v) [kg water / kg dry air] (physics.md §2)."""
    p_v = np.asarray(relative_humidity, dtype=float) * saturation_pressure_pa(temperature_k)
    return 0.622 * p_v / (np.asarray(pressure_pa, dtype=float) - p_v)


def charge_temperature_k(ambient_temperature_k, inlet_pressure_pa, ambient_pressure_pa, turbocharged):
    """Intake-manifold temperature [K]: ambient (NA) or after compressor and intercooler (module docstring)."""
    t_amb = np.asarray(ambient_temperature_k, dtype=float)
    if not turbocharged:
        return t_amb + 0.0 * np.asarray(inlet_pressure_pa, dtype=float)
    pr = np.maximum(np.asarray(inlet_pressure_pa, dtype=float) / ambient_pressure_pa, 1.0)
    dt_c = t_amb * (pr ** (0.4 / 1.4) - 1.0) / COMPRESSOR_EFFICIENCY
    return t_amb + (1.0 - INTERCOOLER_EFFECTIVENESS) * dt_c


def trapped_air_mass_kg(engine: EngineGeometry, inlet_pressure_pa, inlet_temperature_k, water_fraction,
                        residual_fraction):
    """Dry air trapped per cylinder per cycle [kg] (speed-density, module docstring)."""
    p_dry = np.asarray(inlet_pressure_pa, dtype=float) * (1.0 - np.asarray(water_fraction, dtype=float))
    rho = p_dry * dry_air_molar_mass_kg_per_mol() / (R_J_PER_MOL_K * np.asarray(inlet_temperature_k, dtype=float))
    displaced = (1.0 - np.asarray(residual_fraction, dtype=float)) / (1.0 - NOMINAL.internal_egr_fraction)
    return VOLUMETRIC_EFFICIENCY * rho * engine.displacement_per_cylinder_m3 * displaced


def barnes_moss_fmep_pa(rpm):
    """Total friction mep of Heywood (1988) eq. 13.15 [Pa] (the engine core's FMEP)."""
    n_k = np.asarray(rpm, dtype=float) / 1000.0
    return 1e5 * (0.97 + 0.15 * n_k + 0.05 * n_k * n_k)


def friction_mep_pa(rpm):
    """Rubbing friction mep of the drive model [Pa]: FRICTION_FACTOR x Barnes-Moss (module docstring)."""
    return FRICTION_FACTOR * barnes_moss_fmep_pa(rpm)


def target_phi(load, combustion="si"):
    """Equivalence-ratio target vs normalised load u (SI: stoichiometric, enrichment near full load; CI: the
    load is the fuel, CI_MIN_PHI at u = 0 to the smoke limit CI_SMOKE_LIMIT_PHI at u = 1)."""
    u = np.asarray(load, dtype=float)
    if combustion == "ci":
        return CI_MIN_PHI + (CI_SMOKE_LIMIT_PHI - CI_MIN_PHI) * np.clip(u, 0.0, 1.0)
    ramp = np.clip((u - ENRICHMENT_START_LOAD) / (1.0 - ENRICHMENT_START_LOAD), 0.0, 1.0)
    return 1.0 + (FULL_LOAD_PHI - 1.0) * ramp


def external_egr(load, internal_egr_fraction=None, combustion="si"):
    """ECU EGR map: EXTERNAL_EGR_MAX 4u(1-u), reduced so that internal + ECU EGR <= MAX_TOTAL_DILUTION (SI);
    none for the diesel (CI)."""
    u = np.asarray(load, dtype=float)
    if combustion == "ci":
        return np.zeros_like(u)
    hump = EXTERNAL_EGR_MAX * np.clip(4.0 * u * (1.0 - u), 0.0, 1.0)
    x_int = NOMINAL.internal_egr_fraction if internal_egr_fraction is None else internal_egr_fraction
    return np.minimum(hump, np.maximum(MAX_TOTAL_DILUTION - x_int, 0.0))


def boost_ratio(rpm, pr_max):
    """Full-load p_in / p_amb of the boost map (1 for NA when pr_max <= 1)."""
    r = np.clip((np.asarray(rpm, dtype=float) - BOOST_ONSET_RPM) / (BOOST_FULL_RPM - BOOST_ONSET_RPM), 0.0, 1.0)
    return 1.0 + (pr_max - 1.0) * r


# ------------------------------------------------------------------------------------------------ maps
@dataclass(frozen=True, eq=False)
class EcuMaps:
    """Calibrated maps of one engine, arrays of shape (len(rpm_grid), len(load_grid)).

    Attributes
    ----------
    rpm_grid, load_grid : grid axes [rpm], [-]
    max_inlet_pressure_pa : p_max(N) at nominal ambient pressure [Pa], shape (n_rpm,)
    inlet_pressure_pa : p_in of each grid point [Pa]
    spark_advance_deg_btdc : MBT-seeking base spark [deg BTDC]
    phi : equivalence-ratio target [-]
    external_egr_fraction : external EGR [-]
    brake_torque_nm, gross_indicated_torque_nm, fuel_flow_g_per_s, exhaust_temperature_k : nominal outputs
    boost_pressure_ratio_max : PR_max of the boost map (1.0 for NA)
    turbocharged : bool
    engine : EngineGeometry (compression ratio as calibrated)
    min_inlet_pressure_pa : p_in at u = 0 [Pa] (SI: closed throttle; CI: unthrottled)
    combustion : "si" or "ci" (the engine's)
    """

    rpm_grid: np.ndarray
    load_grid: np.ndarray
    max_inlet_pressure_pa: np.ndarray
    inlet_pressure_pa: np.ndarray
    spark_advance_deg_btdc: np.ndarray
    phi: np.ndarray
    external_egr_fraction: np.ndarray
    brake_torque_nm: np.ndarray
    gross_indicated_torque_nm: np.ndarray
    fuel_flow_g_per_s: np.ndarray
    exhaust_temperature_k: np.ndarray
    boost_pressure_ratio_max: float
    turbocharged: bool
    engine: EngineGeometry
    min_inlet_pressure_pa: float = MIN_INLET_PRESSURE_PA
    combustion: str = "si"

    @property
    def injection_timing_deg_btdc(self):
        """CI: the start-of-injection table [deg BTDC] (the same array as ``spark_advance_deg_btdc``)."""
        return self.spark_advance_deg_btdc

    def full_load_torque_nm(self, rpm):
        """Nominal full-load brake torque [N m] vs engine speed (for gear selection)."""
        return np.interp(np.asarray(rpm, dtype=float), self.rpm_grid, self.brake_torque_nm[:, -1])

    def _row_weights(self, rpm):
        n = np.clip(np.asarray(rpm, dtype=float), self.rpm_grid[0], self.rpm_grid[-1])
        j = np.clip(np.searchsorted(self.rpm_grid, n, side="right") - 1, 0, self.rpm_grid.size - 2)
        w = (n - self.rpm_grid[j]) / (self.rpm_grid[j + 1] - self.rpm_grid[j])
        return j, w

    def _rows(self, table, j, w):
        return (1.0 - w)[:, None] * table[j] + w[:, None] * table[j + 1]

    def load_for_torque(self, rpm, torque_nm):
        """Normalised load u in [0, 1] giving the demanded brake torque at nominal conditions."""
        j, w = self._row_weights(rpm)
        rows = self._rows(self.brake_torque_nm, j, w)
        t = np.asarray(torque_nm, dtype=float)
        k = np.clip((rows < t[:, None]).sum(axis=1) - 1, 0, self.load_grid.size - 2)
        idx = np.arange(t.size)
        t0, t1 = rows[idx, k], rows[idx, k + 1]
        frac = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
        return np.clip(self.load_grid[k] + frac * (self.load_grid[k + 1] - self.load_grid[k]), 0.0, 1.0)

    def lookup(self, table_name, rpm, load):
        """Bilinear lookup of a map at (rpm, u)."""
        j, w = self._row_weights(rpm)
        rows = self._rows(getattr(self, table_name), j, w)
        u = np.clip(np.asarray(load, dtype=float), 0.0, 1.0)
        k = np.clip(np.searchsorted(self.load_grid, u, side="right") - 1, 0, self.load_grid.size - 2)
        f = (u - self.load_grid[k]) / (self.load_grid[k + 1] - self.load_grid[k])
        idx = np.arange(u.size)
        return (1.0 - f) * rows[idx, k] + f * rows[idx, k + 1]

    def max_inlet_pressure(self, rpm):
        """p_max(N) at nominal ambient pressure [Pa]."""
        return np.interp(np.asarray(rpm, dtype=float), self.rpm_grid, self.max_inlet_pressure_pa)

    def inlet_pressure_for_load(self, rpm, load, ambient_pressure_pa=NOMINAL.ambient_pressure_pa):
        """p_in = p_min + u (p_max(N) p_amb/p_amb,nom - p_min) [Pa]."""
        p_max = self.max_inlet_pressure(rpm) * (ambient_pressure_pa / NOMINAL.ambient_pressure_pa)
        p_min = np.minimum(self._min_inlet_pressure(ambient_pressure_pa), p_max)
        return p_min + np.clip(load, 0.0, 1.0) * (p_max - p_min)

    def _min_inlet_pressure(self, ambient_pressure_pa):
        if self.combustion == "ci":  # unthrottled: follows the ambient pressure
            return self.min_inlet_pressure_pa * (ambient_pressure_pa / NOMINAL.ambient_pressure_pa)
        return MIN_INLET_PRESSURE_PA

    def load_for_inlet_pressure(self, rpm, inlet_pressure_pa, ambient_pressure_pa=NOMINAL.ambient_pressure_pa):
        """Inverse of :meth:`inlet_pressure_for_load` (clipped to [0, 1])."""
        p_max = self.max_inlet_pressure(rpm) * (ambient_pressure_pa / NOMINAL.ambient_pressure_pa)
        p_min = np.minimum(self._min_inlet_pressure(ambient_pressure_pa), p_max)
        # (an unboosted diesel has p_max = p_min: its load is not the inlet pressure, u = 0 then)
        return np.clip((np.asarray(inlet_pressure_pa, dtype=float) - p_min) / np.maximum(p_max - p_min, 1e-9), 0.0, 1.0)

    def to_arrays(self) -> dict:
        names = ("rpm_grid", "load_grid", "max_inlet_pressure_pa", "inlet_pressure_pa", "spark_advance_deg_btdc",
                 "phi", "external_egr_fraction", "brake_torque_nm", "gross_indicated_torque_nm",
                 "fuel_flow_g_per_s", "exhaust_temperature_k")
        out = {n: getattr(self, n) for n in names}
        out["boost_pressure_ratio_max"] = np.array(self.boost_pressure_ratio_max)
        out["min_inlet_pressure_pa"] = np.array(self.min_inlet_pressure_pa)
        return out


def engine_for(displacement_l: float, n_cylinders: int, turbocharged: bool, combustion: str = "si") -> EngineGeometry:
    """The SI preset scaled to a displacement and cylinder count, with the compression ratio of a current
    engine of that kind (NA_COMPRESSION_RATIO or TURBO_COMPRESSION_RATIO); with ``combustion="ci"`` the
    diesel preset (:data:`pmodes.engine.CI_2L_4CYL_CR`, its compression ratio) scaled the same way."""
    from dataclasses import replace

    from pmodes.engine import CI_2L_4CYL_CR, SI_2L_4CYL_PFI

    if combustion == "ci":
        engine = replace(CI_2L_4CYL_CR.scaled(float(displacement_l), int(n_cylinders)),
                         friction_factor=CI_FRICTION_FACTOR)
        return replace(engine, name=engine.name + "-turbo") if turbocharged else engine
    if combustion != "si":
        raise ValueError(f"combustion = {combustion!r} is not allowed: expected 'si' or 'ci'")

    engine = replace(SI_2L_4CYL_PFI.scaled(float(displacement_l), int(n_cylinders)), friction_factor=FRICTION_FACTOR)
    if turbocharged:
        return replace(engine, compression_ratio=TURBO_COMPRESSION_RATIO, name=engine.name + "-turbo")
    return replace(engine, compression_ratio=NA_COMPRESSION_RATIO)


def _nominal_inputs(engine, fuel, rpm, p_in, load, turbocharged):
    nom = NOMINAL
    t_in = charge_temperature_k(nom.ambient_temperature_k, p_in, nom.ambient_pressure_pa, turbocharged)
    x_v = water_mole_fraction(nom.ambient_temperature_k, nom.relative_humidity, nom.ambient_pressure_pa)
    egr = external_egr(load, combustion=engine.combustion)
    residual = nom.internal_egr_fraction + egr
    air = trapped_air_mass_kg(engine, p_in, t_in, x_v, residual)
    phi = target_phi(load, engine.combustion)
    fuel_mass = phi * air / fuel.stoichiometric_afr()
    omega = specific_humidity_kg_per_kg(nom.ambient_temperature_k, nom.relative_humidity, nom.ambient_pressure_pa)
    return dict(rpm=rpm, air_mass_kg=air, fuel_mass_kg=fuel_mass, specific_humidity_kg_per_kg=omega,
                internal_egr_fraction=residual, inlet_pressure_pa=p_in, inlet_temperature_k=t_in,
                compression_ratio=engine.compression_ratio, wall_temperature_k=engine.wall_temperature_k,
                ambient_pressure_pa=nom.ambient_pressure_pa), phi, egr


def _mbt_run(engine, fuel, rpm, p_in, load, turbocharged, step_deg, iterations=3):
    """Run the grid points with the spark moved to CA50 = MBT target (secant on CA50, 1:1 start)."""
    inputs, phi, egr = _nominal_inputs(engine, fuel, rpm, p_in, load, turbocharged)
    ci = engine.combustion == "ci"
    if ci:  # start of injection, deg BTDC, towards CA50 = CI_CA50_DEG_ATDC
        spark = np.full(rpm.shape, 4.0) + 6.0 * (rpm / 4000.0)
        target, limits, timing_name = CI_CA50_DEG_ATDC, CI_TIMING_LIMITS_DEG, "injection_timing_deg_btdc"
    else:
        spark = np.full(rpm.shape, 25.0) + 10.0 * (1.0 - load) + 4.0 * (rpm / 6000.0)
        target, limits, timing_name = MBT_CA50_DEG_ATDC, SPARK_LIMITS_DEG, "spark_advance_deg_btdc"
    t_res = np.full(rpm.shape, NOMINAL.residual_temperature_k)
    out = None
    for _ in range(iterations + 1):
        out = engine_simulate(**inputs, **{timing_name: spark}, residual_temperature_k=t_res,
                              engine=engine, fuel=fuel, step_deg=step_deg)
        # residual temperature: the point's own exhaust temperature (steady state), clipped to the core's range
        t_res = np.clip(out["exhaust_temperature_k"], 400.0, 1500.0)
        error = out["ca50_deg_atdc"] - target
        spark = np.clip(spark + np.nan_to_num(error), *limits)
    # final run with the last timing (so the stored outputs belong to the stored timing)
    out = engine_simulate(**inputs, **{timing_name: spark}, residual_temperature_k=t_res,
                          engine=engine, fuel=fuel, step_deg=step_deg)
    return out, spark, phi, egr


def _source_fingerprint() -> str:
    import pmodes
    import pmodes.engine

    digest = hashlib.sha256(getattr(pmodes, "__version__", "0").encode())
    digest.update(Path(__file__).read_bytes())
    for path in sorted(Path(pmodes.engine.__file__).parent.glob("*.py")):
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _disk_cache_path(key: tuple) -> Path | None:
    if os.environ.get("PMODES_ECU_DISK_CACHE", "1") in ("0", "false", "no", ""):
        return None
    root = Path(os.environ.get("PMODES_CACHE_DIR") or Path.home() / ".cache" / "pmodes") / "ecu"
    digest = hashlib.sha256((repr(key) + _source_fingerprint()).encode()).hexdigest()[:32]
    return root / f"ecu-{digest}.npz"


def _load_cached(path: Path, engine: EngineGeometry, turbocharged: bool) -> EcuMaps | None:
    try:
        with np.load(path) as data:
            arrays = {k: np.array(data[k]) for k in data.files}
    except (OSError, ValueError, KeyError, EOFError):
        return None
    pr = float(arrays.pop("boost_pressure_ratio_max"))
    p_min = float(arrays.pop("min_inlet_pressure_pa", MIN_INLET_PRESSURE_PA))
    try:
        return EcuMaps(**arrays, boost_pressure_ratio_max=pr, turbocharged=turbocharged, engine=engine,
                       min_inlet_pressure_pa=p_min, combustion=engine.combustion)
    except TypeError:
        return None


def _store_cached(path: Path, maps: EcuMaps) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp.npz")
        with os.fdopen(fd, "wb") as handle:
            np.savez(handle, **maps.to_arrays())
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only or full cache directory only costs a recalibration


@functools.lru_cache(maxsize=256)
def calibrate(engine: EngineGeometry, fuel: Fuel = ISO_OCTANE, turbocharged: bool = False,
              target_power_kw: float | None = None, step_deg: float = CALIBRATION_STEP_DEG) -> EcuMaps:
    """Calibrate the ECU maps of one engine at nominal conditions (cached in memory and on disk).

    Parameters
    ----------
    engine : EngineGeometry
        The engine as installed (its compression ratio is the calibrated one).
    fuel : Fuel
    turbocharged : bool
        Use a boost map sized by ``target_power_kw``.
    target_power_kw : float, optional
        Rated power the boost map must reach at the engine's rated speed (turbo only).
    step_deg : float
        Crank-angle step of the engine core during calibration [deg].

    Returns
    -------
    EcuMaps
    """
    key = (engine, fuel.name, bool(turbocharged), None if target_power_kw is None else round(float(target_power_kw), 3),
           float(step_deg), tuple(_rpm_grid(engine)), tuple(LOAD_GRID))
    path = _disk_cache_path(key)
    if path is not None and path.exists():
        cached = _load_cached(path, engine, bool(turbocharged))
        if cached is not None:
            return cached
    p_amb = NOMINAL.ambient_pressure_pa
    rpm_grid = _rpm_grid(engine)
    pr_max = 1.0
    if turbocharged:
        pr_max = _size_boost(engine, fuel, target_power_kw, step_deg)
    p_max_rpm = p_amb * (boost_ratio(rpm_grid, pr_max) if turbocharged else np.full(rpm_grid.size, WOT_PRESSURE_RATIO))
    p_min = CI_MIN_INLET_PRESSURE_RATIO * p_amb if engine.combustion == "ci" else MIN_INLET_PRESSURE_PA
    p_max_rpm = np.maximum(p_max_rpm, p_min)
    rpm2, load2 = np.meshgrid(rpm_grid, LOAD_GRID, indexing="ij")
    p_max2 = np.repeat(p_max_rpm[:, None], LOAD_GRID.size, axis=1)
    p_in2 = p_min + load2 * (p_max2 - p_min)
    out, spark, phi, egr = _mbt_run(engine, fuel, rpm2.ravel(), p_in2.ravel(), load2.ravel(), turbocharged, step_deg)
    shape = rpm2.shape
    brake = out["brake_torque_nm"].reshape(shape)
    # the inversion needs rows strictly increasing in load (they are physically; guard against noise)
    brake = np.maximum.accumulate(brake + 1e-9 * np.arange(LOAD_GRID.size)[None, :], axis=1)
    maps = EcuMaps(
        rpm_grid=rpm_grid.copy(), load_grid=LOAD_GRID.copy(), max_inlet_pressure_pa=p_max_rpm,
        inlet_pressure_pa=p_in2, spark_advance_deg_btdc=spark.reshape(shape), phi=phi.reshape(shape),
        external_egr_fraction=egr.reshape(shape), brake_torque_nm=brake,
        gross_indicated_torque_nm=out["gross_indicated_torque_nm"].reshape(shape),
        fuel_flow_g_per_s=out["fuel_flow_g_per_s"].reshape(shape),
        exhaust_temperature_k=out["exhaust_temperature_k"].reshape(shape),
        boost_pressure_ratio_max=float(pr_max), turbocharged=bool(turbocharged), engine=engine,
        min_inlet_pressure_pa=float(p_min), combustion=engine.combustion,
    )
    if path is not None:
        _store_cached(path, maps)
    return maps


def _size_boost(engine, fuel, target_power_kw, step_deg) -> float:
    """PR_max giving ``target_power_kw`` at rated speed, full load (power is near-linear in p_in)."""
    if target_power_kw is None or not target_power_kw > 0.0:
        return 1.8
    rpm = np.full(2, engine.rated_speed_rpm)
    pr = np.array([1.0, 2.0])
    p_in = pr * NOMINAL.ambient_pressure_pa
    out, *_ = _mbt_run(engine, fuel, rpm, p_in, np.ones(2), True, step_deg, iterations=2)
    power = out["brake_power_kw"]
    slope = (power[1] - power[0]) / (pr[1] - pr[0])
    if not slope > 0.0:
        return MAX_BOOST_PRESSURE_RATIO
    pr_max = pr[0] + (target_power_kw - power[0]) / slope
    return float(min(max(pr_max, 1.05), MAX_BOOST_PRESSURE_RATIO)) if math.isfinite(pr_max) else 1.8

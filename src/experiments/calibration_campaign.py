"""The calibration surrogate's campaign: closed-mode drives of one cycle with space-filling spark/EGR tables.

Issue 17 item 3. Under the torque-based ECU (``DriveSettings.torque_control = "closed"``) the drive (gear,
engine speed, brake-torque demand, fuel cut-off) is the same whatever the calibration; only the air, fuel,
emissions and exhaust temperature change. So the per-second response the optimiser needs is a function of the
second's operating point and of the table values the ECU reads there:

    inputs  :data:`FEATURES`: engine speed [rpm], brake-torque demand [N m], cylinder-wall temperature [K]
            (the carried thermal state; it moves by < 2 K between calibrations), the local spark offset [deg] and
            the local extra EGR [-] (the tables bilinearly interpolated at that second's speed and ECU load)
    targets :data:`TARGETS`: fuel flow [g/s], NO [g/s], CO [g/s], exhaust temperature [K] and the inlet
            pressure [Pa] the torque-based ECU set (it fixes the ECU load where the tables are read; on the ECU's
            load axis, load = (p - p_min) / (p_max(N) - p_min), :func:`base_series`)

Rows are the fuelled seconds (in cut-off seconds fuel and emissions are zero whatever the tables).

Design (:func:`design_tables`)
    A Latin hypercube (``scipy.stats.qmc``) over the values of both tables at a coarse 3 x 3 grid of nodes
    (:data:`COARSE_RPM_NODES` x :data:`COARSE_LOAD_NODES`, 18 dimensions), interpolated bilinearly onto the
    tables' breakpoints: smooth tables like a calibrator's, whose local values still fill the bounds.

Cache
    One ``.npz`` per campaign under ``<data_dir>/calibration/<key>.npz``, the key the SHA-256 of the campaign's
    description (cycle, vehicle, settings, design, seed, pMODES' physics digest): a second run with the same
    config reads it back (:func:`load_or_build_campaign`).
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

__all__ = ["FEATURES", "TARGETS", "EXTENSIVE_TARGETS", "Campaign", "design_tables", "case_rows",
           "lookup_features", "wall_response_k", "build_campaign", "describe_campaign", "load_or_build_campaign",
           "campaign_key"]

FEATURES = ("rpm", "torque_demand_nm", "wall_temperature_k", "spark_offset_deg", "egr_table_fraction")
TARGETS = ("fuel_flow_g_per_s", "no_g_per_s", "co_g_per_s", "exhaust_temperature_k", "inlet_pressure_pa")
#: Targets whose cycle total is the sum of the per-second values (1-s seconds): [g].
EXTENSIVE_TARGETS = ("fuel_flow_g_per_s", "no_g_per_s", "co_g_per_s")
COARSE_RPM_NODES = (700.0, 1600.0, 3200.0)
COARSE_LOAD_NODES = (0.0, 0.3, 0.75)
CAMPAIGN_FORMAT_VERSION = 3


@dataclass(frozen=True)
class Campaign:
    """A simulated design: ``tables`` (n_cases, 2, n_rpm, n_load) [spark deg, EGR -], per-row ``features`` /
    ``targets`` (:data:`FEATURES`, :data:`TARGETS`) with their ``case`` index, the cases' simulated cycle
    totals ``totals_g`` (n_cases, 3) [fuel, NO, CO g], the ``base`` run's per-second series (fuelled seconds:
    rpm, torque_demand_nm, wall_temperature_k, load_fraction) and its totals, and the cold-start ``wall_s``."""

    tables: np.ndarray
    features: np.ndarray
    targets: np.ndarray
    case: np.ndarray
    totals_g: np.ndarray
    base: dict
    base_totals_g: np.ndarray
    rpm_breakpoints: tuple
    load_breakpoints: tuple
    wall_s: float
    key: str = ""

    @property
    def n_cases(self) -> int:
        return int(self.tables.shape[0])


def design_tables(n_cases: int, spark_bounds_deg, egr_bounds, seed: int, rpm_breakpoints, load_breakpoints):
    """``n_cases`` smooth table pairs (module docstring), shape (n_cases, 2, n_rpm, n_load): [spark deg, EGR -]."""
    from scipy.stats import qmc

    from pmodes.drive.calibration_tables import bilinear_weights

    n_nodes = len(COARSE_RPM_NODES) * len(COARSE_LOAD_NODES)
    unit = qmc.LatinHypercube(d=2 * n_nodes, seed=np.random.default_rng(seed)).random(int(n_cases))
    low = np.repeat([spark_bounds_deg[0], egr_bounds[0]], n_nodes)
    high = np.repeat([spark_bounds_deg[1], egr_bounds[1]], n_nodes)
    nodes = qmc.scale(unit, low, high).reshape(int(n_cases), 2, n_nodes)
    rr, ll = np.meshgrid(rpm_breakpoints, load_breakpoints, indexing="ij")
    weights = bilinear_weights(COARSE_RPM_NODES, COARSE_LOAD_NODES, rr.ravel(), ll.ravel())
    return (nodes @ weights.T).reshape(int(n_cases), 2, len(rpm_breakpoints), len(load_breakpoints))


def to_calibration(pair, rpm_breakpoints, load_breakpoints):
    """A (2, n_rpm, n_load) array [spark deg, EGR -] as validated ``CalibrationTables``."""
    from pmodes.drive.calibration_tables import CalibrationTables

    return CalibrationTables(rpm_breakpoints, load_breakpoints, pair[0], pair[1])


def lookup_features(rpm, torque_demand_nm, wall_temperature_k, load_fraction, pair, rpm_breakpoints,
                    load_breakpoints):
    """The :data:`FEATURES` matrix of some seconds: their operating point and the tables ``pair`` (2, n_rpm,
    n_load) read at (rpm, load_fraction)."""
    from pmodes.drive.calibration_tables import bilinear_clamped

    spark = bilinear_clamped(rpm_breakpoints, load_breakpoints, pair[0], rpm, load_fraction)
    egr = bilinear_clamped(rpm_breakpoints, load_breakpoints, pair[1], rpm, load_fraction)
    return np.column_stack([rpm, torque_demand_nm, wall_temperature_k, spark, egr])


def case_rows(series: dict, pair, rpm_breakpoints, load_breakpoints):
    """``(features, targets)`` of one closed-mode run's fuelled seconds, the tables read at the actual load."""
    fuelled = ~np.asarray(series["fuel_cutoff"], dtype=bool)
    features = lookup_features(series["rpm"][fuelled], series["torque_demand_nm"][fuelled],
                               series["wall_temperature_k"][fuelled], series["load_fraction"][fuelled], pair,
                               rpm_breakpoints, load_breakpoints)
    targets = np.column_stack([series[name][fuelled] for name in TARGETS])
    return features, targets


def _totals_g(totals: dict) -> np.ndarray:
    return np.array([float(totals["fuel_kg"]) * 1e3, float(totals["no_g"]), float(totals["co_g"])])


def base_series(result) -> dict:
    """What the optimiser keeps of a run: the fuelled seconds' operating point, ECU load, and the ECU's load
    axis there (``p_min_pa``, ``p_span_pa``: load = (p - p_min) / p_span at nominal ambient pressure, as the
    torque-based ECU reads it, :func:`pmodes.drive.simulation.torque_controlled_run`)."""
    s = result.series
    fuelled = ~np.asarray(s["fuel_cutoff"], dtype=bool)
    out = {name: np.asarray(s[name], dtype=float)[fuelled]
           for name in ("time_s", "rpm", "torque_demand_nm", "wall_temperature_k", "load_fraction")}
    p_min = result.maps.inlet_pressure_for_load(out["rpm"], np.zeros(out["rpm"].size))
    out["p_min_pa"] = p_min
    out["p_span_pa"] = np.maximum(result.maps.inlet_pressure_for_load(out["rpm"], np.ones(out["rpm"].size)) - p_min,
                                  1e-9)
    return out


def wall_response_k(time_s) -> np.ndarray:
    """d T_wall(t_i) / d u(t_k) [K] between the given seconds (row i, column k): pMODES' cylinder wall lags
    (:func:`pmodes.drive.simulation.lag`, tau :data:`pmodes.drive.simulation.WALL_TAU_S`) towards a target
    linear in the ECU load (:func:`pmodes.drive.warmup.warm_wall_rise_k`), so a load change at second k moves
    the wall at every later second by slope x a (1 - a)^(i - 1 - k), a = 1 - exp(-1 s / tau)."""
    import math

    from pmodes.drive import simulation
    from pmodes.drive.warmup import warm_wall_rise_k

    slope_k = float(warm_wall_rise_k(1.0, 0.0, 1.0) - warm_wall_rise_k(0.0, 0.0, 1.0))
    a = 1.0 - math.exp(-1.0 / simulation.WALL_TAU_S)
    t = np.asarray(time_s, dtype=float)
    steps = t[:, None] - t[None, :] - 1.0  # i - 1 - k on the 1-s grid
    with np.errstate(over="ignore", invalid="ignore"):
        return np.where(steps >= 0.0, slope_k * a * (1.0 - a) ** np.maximum(steps, 0.0), 0.0)


def build_campaign(cycle, vehicle, settings, design, *, progress=True) -> Campaign:
    """Drive ``cycle`` once with the base calibration and once per table pair of ``design`` (n, 2, n_rpm,
    n_load), closed torque control, one after another (the 2 shared cores)."""
    from pmodes import drive
    from pmodes.drive.calibration_tables import DEFAULT_LOAD_BREAKPOINTS, DEFAULT_RPM_BREAKPOINTS

    rpm_bp, load_bp = DEFAULT_RPM_BREAKPOINTS, DEFAULT_LOAD_BREAKPOINTS
    start = time.perf_counter()
    settings = replace(settings, torque_control="closed")
    base = drive.simulate(cycle, vehicle, replace(settings, calibration=None))
    features, targets, case, totals = [], [], [], []
    for k, pair in enumerate(design):
        result = drive.simulate(cycle, vehicle, replace(settings, calibration=to_calibration(pair, rpm_bp, load_bp)))
        f, t = case_rows(result.series, pair, rpm_bp, load_bp)
        features.append(f)
        targets.append(t)
        case.append(np.full(len(f), k))
        totals.append(_totals_g(result.totals))
        if progress and (k + 1) % 10 == 0:
            print(f"calibration campaign: {k + 1}/{len(design)} cases ({time.perf_counter() - start:.0f} s)",
                  file=sys.stderr, flush=True)
    return Campaign(tables=np.asarray(design, dtype=float), features=np.concatenate(features),
                    targets=np.concatenate(targets), case=np.concatenate(case), totals_g=np.array(totals),
                    base=base_series(base), base_totals_g=_totals_g(base.totals), rpm_breakpoints=rpm_bp,
                    load_breakpoints=load_bp, wall_s=time.perf_counter() - start)


def describe_campaign(cycle, vehicle_id, settings, n_cases, spark_bounds_deg, egr_bounds, seed) -> dict:
    """What makes a campaign (its cache key's content, logged with it)."""
    return {"cycle": cycle.name, "n_seconds": int(cycle.time_s.size - 1), "vehicle_id": vehicle_id,
            "settings": repr(replace(settings, torque_control="closed", calibration=None)),
            "n_cases": int(n_cases), "spark_offset_deg": [float(v) for v in spark_bounds_deg],
            "egr_fraction": [float(v) for v in egr_bounds], "seed": int(seed),
            "coarse_nodes": [COARSE_RPM_NODES, COARSE_LOAD_NODES]}


def campaign_key(description: dict) -> str:
    """16 hex digits of the SHA-256 of the campaign's description (sorted-key JSON)."""
    from pmodes.provenance import physics_digest

    text = json.dumps({**description, "pmodes_physics": physics_digest(),
                       "format_version": CAMPAIGN_FORMAT_VERSION}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _save(path: Path, campaign: Campaign, description: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez_compressed(tmp, tables=campaign.tables, features=campaign.features, targets=campaign.targets,
                        case=campaign.case, totals_g=campaign.totals_g, base_totals_g=campaign.base_totals_g,
                        rpm_breakpoints=np.array(campaign.rpm_breakpoints),
                        load_breakpoints=np.array(campaign.load_breakpoints), wall_s=campaign.wall_s,
                        description=json.dumps(description, default=str),
                        units=json.dumps({"tables": "[deg, -]", "features": FEATURES, "targets": TARGETS,
                                          "totals_g": "fuel, NO, CO [g]"}),
                        **{f"base_{k}": v for k, v in campaign.base.items()})
    tmp.replace(path)


def _load(path: Path, key: str) -> Campaign:
    with np.load(path) as z:
        base = {k[5:]: z[k] for k in z.files if k.startswith("base_") and k != "base_totals_g"}
        return Campaign(tables=z["tables"], features=z["features"], targets=z["targets"], case=z["case"],
                        totals_g=z["totals_g"], base=base, base_totals_g=z["base_totals_g"],
                        rpm_breakpoints=tuple(z["rpm_breakpoints"]), load_breakpoints=tuple(z["load_breakpoints"]),
                        wall_s=float(z["wall_s"]), key=key)


def load_or_build_campaign(data_dir, description: dict, cycle, vehicle, settings, design_fn):
    """``(campaign, reused)``: the cached campaign of ``description`` under ``<data_dir>/calibration/``, or a
    new one built from ``design_fn()`` and saved there."""
    key = campaign_key(description)
    path = Path(data_dir) / "calibration" / f"{key}.npz"
    if path.exists():
        return _load(path, key), True
    campaign = replace(build_campaign(cycle, vehicle, settings, design_fn()), key=key)
    _save(path, campaign, description)
    return campaign, False

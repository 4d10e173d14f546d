"""``run(cfg)`` of ``python -m experiments.calibrate``: spark/EGR calibration under a cycle NO limit.

Issue 17 (docs/design.md §4, "Calibrate with the surrogate"). What runs now:
    1. The cycle (``cycle``, cut to ``simulator.duration_s`` seconds if set) and the vehicle (``vehicle``
       group) are driven with the base calibration and pMODES' torque-based ECU (``torque_control =
       "closed"``: the delivered torque is the demand whatever the spark and EGR, so a calibration changes fuel
       and emissions, never the drive), with the ``simulator.fuelling_protocol``'s settings.
    2. The NO limit is ``nox_limit_fraction`` x the base cycle NO [g].
    3. The uniform-retard baseline (:func:`pmodes.drive.uniform_retard_for_no_limit`): the smallest spark
       retard everywhere that meets the limit, and its fuel.
    4. MLflow (one run): params (the overrides), the resolved config, metrics ``base/fuel_g``, ``base/no_g``,
       ``limit/no_g``, ``uniform_retard/{retard_deg,fuel_g,no_g,fuel_change_pct,n_simulations}``,
       ``time_s``; the baseline as a calibration-table file ``calibration/uniform_retard.json``
       (:mod:`pmodes.drive.calibration_tables`, loadable with ``python -m pmodes drive --calibration``).
    Returns the baseline's cycle fuel [g] (what a sweeper would minimise).

Not built yet: the calibration surrogate (a design of spark/EGR tables x cycles simulated with pMODES in the
closed mode, a model of cycle NO and fuel per table cell), the table optimiser on it under the NO limit, and
the re-simulation of the optimised tables with pMODES beside the uniform-retard baseline.
"""

from __future__ import annotations

import sys
import time
import traceback

from experiments import tracking as trk

__all__ = ["run", "drive_settings", "calibration_cycle"]


def calibration_cycle(name: str, duration_s=None):
    """The bundled cycle or commute ``name``, cut to its first ``duration_s`` seconds if given."""
    from pmodes.vehicle import DriveCycle, load_cycle

    cycle = load_cycle(str(name))
    if duration_s is None or int(duration_s) >= cycle.time_s.size - 1:
        return cycle
    n = int(duration_s) + 1
    return DriveCycle(name=f"{cycle.name}[:{int(duration_s)}s]", time_s=cycle.time_s[:n],
                      speed_mps=cycle.speed_mps[:n], source=cycle.source)


def drive_settings(cfg):
    """The base DriveSettings: torque-based ECU, the fuelling protocol's fields (``simulator`` group)."""
    from pmodes import drive

    from experiments.data import case_options

    if str(cfg.simulator.engine) != "si":
        raise ValueError(f"simulator.engine = {cfg.simulator.engine!r} is not allowed: the calibration tables hold "
                         "spark offsets of a gasoline engine (expected 'si')")
    return drive.DriveSettings(torque_control="closed",
                               **case_options(cfg.simulator, cfg.vehicle).drive_overrides())


def _vehicle(cfg):
    from pmodes import drive
    from pmodes.vehicle import load_vehicle

    return drive.default_vehicle() if cfg.vehicle.vehicle_id is None else load_vehicle(str(cfg.vehicle.vehicle_id))


def _check_fraction(value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 < value <= 1.0:
        raise ValueError(f"nox_limit_fraction = {value!r} is not allowed: expected a fraction in (0, 1] of the base "
                         "calibration's cycle NO")
    return float(value)


def run(cfg) -> float:
    """Run the calibration job of a composed ``calibrate.yaml`` config (module docstring)."""
    import mlflow
    from omegaconf import OmegaConf
    from pmodes import drive
    from pmodes.drive.calibration_tables import CalibrationTables

    fraction = _check_fraction(cfg.nox_limit_fraction)
    settings = drive_settings(cfg)
    client = trk.probe(cfg.tracking)  # an unreachable store fails here, before any simulation
    experiment_id = trk.get_or_create_experiment(client, cfg.tracking)
    tags = {"maltese.study": str(cfg.tracking.experiment_name), "maltese.cycle": str(cfg.cycle),
            **{str(k): str(v) for k, v in (cfg.tracking.tags or {}).items()}, **trk.git_tags()}
    if cfg.tracking.parent_run_id:
        tags["mlflow.parentRunId"] = str(cfg.tracking.parent_run_id)
    mlflow.set_tracking_uri(trk.tracking_uri(cfg.tracking))
    active = mlflow.start_run(experiment_id=experiment_id, run_name=cfg.tracking.run_name or f"calibrate-{cfg.cycle}",
                              tags=tags)
    status = "FAILED"
    try:
        resolved = OmegaConf.to_container(cfg, resolve=True)
        resolved.pop("hydra", None)
        params = trk.user_params(resolved, cfg.tracking.get("overrides") or ())
        params.update({"cycle": str(cfg.cycle), "nox_limit_fraction": str(fraction),
                       "baseline.tolerance_deg": str(cfg.baseline.tolerance_deg),
                       "vehicle.vehicle_id": str(cfg.vehicle.vehicle_id), "drive.torque_control": "closed"})
        mlflow.log_params(params)
        mlflow.log_text(OmegaConf.to_yaml(resolved), "config.yaml")
        start = time.perf_counter()
        cycle = calibration_cycle(cfg.cycle, cfg.simulator.duration_s)
        vehicle = _vehicle(cfg)
        base = drive.simulate(cycle, vehicle, settings).totals
        limit_g = fraction * float(base["no_g"])
        baseline = drive.uniform_retard_for_no_limit(cycle, limit_g, vehicle, settings=settings,
                                                     tolerance_deg=float(cfg.baseline.tolerance_deg))
        metrics = {"base/fuel_g": float(base["fuel_kg"]) * 1e3, "base/no_g": float(base["no_g"]),
                   "limit/no_g": limit_g, "uniform_retard/retard_deg": baseline.retard_deg,
                   "uniform_retard/fuel_g": baseline.fuel_g, "uniform_retard/no_g": baseline.no_g,
                   "uniform_retard/fuel_change_pct": 100.0 * (baseline.fuel_g / baseline.base_fuel_g - 1.0),
                   "uniform_retard/n_simulations": float(baseline.n_simulations),
                   "time_s": time.perf_counter() - start}
        mlflow.log_metrics(metrics)
        tables = CalibrationTables.uniform(spark_offset_deg=-baseline.retard_deg)
        mlflow.log_dict({"description": f"uniform spark retard {baseline.retard_deg:g} deg meeting cycle NO "
                                        f"<= {limit_g:.6g} g on {cycle.name}", **tables.to_dict()},
                        "calibration/uniform_retard.json")
        print(f"{cycle.name}: base {metrics['base/fuel_g']:.2f} g fuel, {metrics['base/no_g']:.4f} g NO; NO limit "
              f"{limit_g:.4f} g: uniform retard {baseline.retard_deg:g} deg, {baseline.fuel_g:.2f} g fuel "
              f"({metrics['uniform_retard/fuel_change_pct']:+.2f} %), {baseline.n_simulations} runs "
              f"(MLflow run {active.info.run_id})", flush=True)
        status = "FINISHED"
        return baseline.fuel_g
    except KeyboardInterrupt:
        status = "KILLED"
        raise
    except BaseException as exc:
        mlflow.set_tag("error", f"{type(exc).__name__}: {exc}"[:5000])
        mlflow.log_text(traceback.format_exc(), "error.txt")
        print(f"MLflow run {active.info.run_id} FAILED: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
        raise
    finally:
        mlflow.end_run(status=status)

"""``run(cfg)`` of ``python -m experiments.calibrate``: spark/EGR calibration under a cycle NO limit.

Issue 17 (docs/design.md §4, "Calibrate with the surrogate"). The job:
    1. The cycle (``cycle``, cut to ``simulator.duration_s`` seconds if set) and the vehicle (``vehicle``
       group) are driven with the base calibration and pMODES' torque-based ECU (``torque_control =
       "closed"``: the delivered torque is the demand whatever the spark and EGR, so a calibration changes fuel
       and emissions, never the drive), with the ``simulator.fuelling_protocol``'s settings.
    2. The NO limit: ``nox_limit_g_per_km`` x the cycle distance if set, else ``nox_limit_fraction`` x the base
       cycle NO [g].
    3. The calibration surrogate (:mod:`experiments.calibration_campaign`, :mod:`experiments.calibration_surrogate`):
       a campaign of ``calibrate.campaign.n_cases`` closed-mode drives of the cycle with space-filling table
       pairs, cached under ``paths.data_dir``; a per-second model (``calibrate.surrogate.model``) of fuel, NO,
       CO and exhaust temperature, cached alike; its held-out accuracy (``surrogate/test/...``).
    4. The uniform-retard baseline (:func:`pmodes.drive.uniform_retard_for_no_limit`).
    5. The table optimiser (:mod:`experiments.calibration_optimiser`, SLSQP with autograd gradients of the
       surrogate's cycle totals, bounds and neighbour steps ``calibrate.bounds``), started from the baseline's
       tables; the optimum re-simulated with pMODES. If the simulated NO exceeds the limit
       (``calibrate.optimiser.bias_correction``), the surrogate's cycle totals are scaled by simulated /
       predicted, the tables re-read at the re-simulated run's loads, and the optimiser runs once more (one
       more pMODES run). A limit the surrogate cannot meet within the bounds is reported with the lowest NO it
       reaches (then those tables are re-simulated), not raised.
    6. MLflow (one run): params, the resolved config, metrics (``base/*``, ``limit/no_g``, ``uniform_retard/*``,
       ``surrogate/*``, ``calibrated/*``, ``time/*``, ``pmodes_instead/*``), the tables as calibration files
       (``calibration/uniform_retard.json``, ``calibration/optimised.json``, loadable with ``python -m pmodes
       drive --calibration``), their heat maps (``figures/optimised_tables.png``) and ``summary.json``.
    The last line of stdout is the summary JSON (:data:`SUMMARY_KEYS`). Returns the calibrated, re-simulated
    cycle fuel [g] (what a sweeper would minimise).
"""

from __future__ import annotations

import time

from experiments import tracking as trk

__all__ = ["run", "drive_settings", "calibration_cycle", "SUMMARY_KEYS"]

SUMMARY_KEYS = ("base_fuel_g", "base_no_g", "no_limit_g", "cal_fuel_g_predicted", "cal_no_g_predicted",
                "cal_fuel_g_simulated", "cal_no_g_simulated", "uniform_retard_fuel_g_simulated",
                "surrogate_evaluations", "wall_s")


def calibration_cycle(name: str, duration_s=None):
    """The bundled cycle or commute ``name``, cut to its first ``duration_s`` seconds if given."""
    from pmodes.vehicle import DriveCycle, load_cycle

    try:
        cycle = load_cycle(str(name))
    except KeyError as exc:
        raise ValueError(f"cycle = {name!r} is not allowed: {exc.args[0]}") from None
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

    if cfg.vehicle.vehicle_id is None:
        return drive.default_vehicle()
    try:
        return load_vehicle(str(cfg.vehicle.vehicle_id))
    except KeyError as exc:
        raise ValueError(f"vehicle.vehicle_id = {cfg.vehicle.vehicle_id!r} is not allowed: {exc.args[0]} (the ids "
                         "are those of pmodes.vehicle.load_vehicles())") from None


def _check_fraction(value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 < value <= 1.0:
        raise ValueError(f"nox_limit_fraction = {value!r} is not allowed: expected a fraction in (0, 1] of the base "
                         "calibration's cycle NO")
    return float(value)




def _check_limit_per_km(value):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 < value < float("inf"):
        raise ValueError(f"nox_limit_g_per_km = {value!r} is not allowed: expected a cycle NO limit in g/km > 0, or "
                         "null to use nox_limit_fraction")
    return float(value)


def _bounds(cfg):
    from experiments.calibration_optimiser import TableBounds

    b = cfg.calibrate.bounds
    return TableBounds(spark_offset_deg=tuple(float(v) for v in b.spark_offset_deg),
                       egr_fraction=tuple(float(v) for v in b.egr_fraction),
                       spark_step_deg=float(b.spark_step_deg), egr_step=float(b.egr_step))


def _start_tables(cfg):
    """The optimiser's start from ``calibrate.start_tables`` (validated: format, shape, finite cells within the
    bounds, the campaign's breakpoints), or None."""
    import numpy as np
    from pmodes.drive.calibration_tables import (
        DEFAULT_LOAD_BREAKPOINTS,
        DEFAULT_RPM_BREAKPOINTS,
        load_calibration_tables,
    )

    path = cfg.calibrate.get("start_tables")
    if path is None:
        return None
    try:
        tables = load_calibration_tables(str(path))
    except ValueError as exc:
        raise ValueError(f"calibrate.start_tables = {str(path)!r} is not allowed: {exc}") from None
    if tables.rpm_breakpoints != DEFAULT_RPM_BREAKPOINTS or tables.load_breakpoints != DEFAULT_LOAD_BREAKPOINTS:
        raise ValueError(f"calibrate.start_tables = {str(path)!r} is not allowed: expected the default breakpoints "
                         f"rpm {DEFAULT_RPM_BREAKPOINTS} x load {DEFAULT_LOAD_BREAKPOINTS} (the surrogate's tables)")
    pair = np.array([tables.spark_offset_deg, tables.egr_fraction])
    b = _bounds(cfg)
    for k, (name, (lo, hi)) in enumerate((("spark_offset_deg", b.spark_offset_deg), ("egr_fraction", b.egr_fraction))):
        if pair[k].min() < lo or pair[k].max() > hi:
            raise ValueError(f"calibrate.start_tables = {str(path)!r} is not allowed: {name} spans "
                             f"[{pair[k].min():g}, {pair[k].max():g}], outside calibrate.bounds.{name} = "
                             f"[{lo:g}, {hi:g}]")
    return pair


def _seeds(seed):
    """Children of the root seed: (design, split, model)."""
    import numpy as np

    design, split, model = np.random.SeedSequence(int(seed)).spawn(3)
    return design, split, int(model.generate_state(1)[0] >> 1)


def _totals_g(totals):
    return {"fuel_g": float(totals["fuel_kg"]) * 1e3, "no_g": float(totals["no_g"]), "co_g": float(totals["co_g"])}


def _surrogate(cfg, cycle, vehicle, settings, log):
    """The cached or new campaign and fitted surrogate: ``(campaign, model, metrics, times)``."""
    from hydra.utils import instantiate
    from omegaconf import OmegaConf
    from pmodes.drive.calibration_tables import DEFAULT_LOAD_BREAKPOINTS, DEFAULT_RPM_BREAKPOINTS

    from experiments import calibration_campaign as cc
    from experiments.calibration_surrogate import load_or_fit_surrogate, split_cases

    camp_cfg = cfg.calibrate.campaign
    design_seed, split_seed, model_seed = _seeds(camp_cfg.seed)
    spark, egr = tuple(camp_cfg.spark_offset_deg), tuple(camp_cfg.egr_fraction)
    description = cc.describe_campaign(cycle, cfg.vehicle.vehicle_id, settings, int(camp_cfg.n_cases), spark, egr,
                                       int(camp_cfg.seed))
    start = time.perf_counter()
    campaign, reused = cc.load_or_build_campaign(
        cfg.paths.data_dir, description, cycle, vehicle, settings,
        lambda: cc.design_tables(int(camp_cfg.n_cases), spark, egr, design_seed, DEFAULT_RPM_BREAKPOINTS,
                                 DEFAULT_LOAD_BREAKPOINTS))
    campaign_s = time.perf_counter() - start
    log(f"calibration campaign {campaign.key}: {campaign.n_cases} cases, {len(campaign.features)} rows "
        f"({'reused from the cache' if reused else f'simulated in {campaign.wall_s:.0f} s'})")
    s_cfg = cfg.calibrate.surrogate
    split = split_cases(campaign.n_cases, float(s_cfg.validation_fraction), float(s_cfg.test_fraction), split_seed)
    model_cfg = OmegaConf.to_container(s_cfg.model, resolve=True)
    start = time.perf_counter()
    model, metrics, fit_s, model_reused = load_or_fit_surrogate(
        cfg.paths.data_dir, campaign, lambda: instantiate(s_cfg.model, random_state=model_seed), model_cfg, split,
        model_seed)
    times = {"campaign_s": campaign_s if not reused else 0.0, "campaign_cold_s": campaign.wall_s,
             "campaign_reused": float(reused), "fit_s": fit_s, "surrogate_reused": float(model_reused),
             "surrogate_ready_s": campaign_s + time.perf_counter() - start}
    fuel_pct, no_pct = (metrics[f"test/total_error_pct/{k}/lookup_predicted"] for k in ("fuel", "no"))
    log(f"calibration surrogate: test cases' cycle totals within {fuel_pct:.2f} % (fuel), {no_pct:.2f} % (NO) "
        "on average "
        f"({'reused' if model_reused else f'fitted in {fit_s:.0f} s'})")
    return campaign, model, metrics, times


def _simulate_tables(cycle, vehicle, settings, pair, campaign):
    from dataclasses import replace

    from pmodes import drive

    from experiments.calibration_campaign import to_calibration

    tables = to_calibration(pair, campaign.rpm_breakpoints, campaign.load_breakpoints)
    return drive.simulate(cycle, vehicle, replace(settings, calibration=tables)), tables


def _optimise(cfg, totals, limit_g, bounds, shape, x0):
    """SLSQP on the surrogate; an unreachable limit gives the lowest-NO tables, flagged."""
    from experiments.calibration_optimiser import minimum_no, optimise_tables

    o = cfg.calibrate.optimiser
    best = optimise_tables(totals, limit_g, bounds, shape, x0, max_iterations=int(o.max_iterations),
                           tolerance=float(o.tolerance))
    if best.feasible:
        return best, None
    lowest = minimum_no(totals, bounds, shape, x0, max_iterations=int(o.max_iterations))
    return (lowest if lowest.totals_g[1] < best.totals_g[1] else best), float(min(lowest.totals_g[1],
                                                                                   best.totals_g[1]))


def _calibrate(cfg, cycle, vehicle, settings, campaign, model, limit_g, baseline_pair, log):
    """Optimise, re-simulate, correct the bias once if NO misses the limit: a dict of what happened."""
    import numpy as np

    from experiments.calibration_campaign import base_series
    from experiments.calibration_surrogate import cycle_totals_model

    bounds = _bounds(cfg)
    shape = (len(campaign.rpm_breakpoints), len(campaign.load_breakpoints))
    totals = cycle_totals_model(model, campaign.base, campaign.rpm_breakpoints, campaign.load_breakpoints)
    start = time.perf_counter()
    best, unreachable = _optimise(cfg, totals, limit_g, bounds, shape, baseline_pair)
    optimise_s = time.perf_counter() - start
    evaluations = totals.evaluations
    iterations = best.iterations
    start = time.perf_counter()
    result, tables = _simulate_tables(cycle, vehicle, settings, best.pair, campaign)
    simulate_s = time.perf_counter() - start
    runs, corrected, first = 1, False, None
    sim = _totals_g(result.totals)
    if unreachable is None and sim["no_g"] > limit_g and bool(cfg.calibrate.optimiser.bias_correction):
        first = {"predicted": best.totals_g.copy(), "simulated": dict(sim)}
        bias = np.array([sim["fuel_g"], sim["no_g"], sim["co_g"]]) / best.totals_g
        log(f"calibration: re-simulated NO {sim['no_g']:.4f} g > limit {limit_g:.4f} g (predicted "
            f"{best.totals_g[1]:.4f} g): cycle totals x {bias[0]:.4f} (fuel), {bias[1]:.4f} (NO), re-optimising once")
        totals = cycle_totals_model(model, base_series(result), campaign.rpm_breakpoints, campaign.load_breakpoints,
                                    bias=bias)
        start = time.perf_counter()
        best, unreachable = _optimise(cfg, totals, limit_g, bounds, shape, best.pair)
        optimise_s += time.perf_counter() - start
        evaluations += totals.evaluations
        iterations += best.iterations
        result, tables = _simulate_tables(cycle, vehicle, settings, best.pair, campaign)
        runs, corrected, sim = 2, True, _totals_g(result.totals)
    return {"best": best, "tables": tables, "simulated": sim, "unreachable_no_g": unreachable,
            "evaluations": evaluations, "iterations": iterations, "pmodes_runs": runs, "bias_corrected": corrected,
            "first_pass": first, "optimise_s": optimise_s, "simulate_s": simulate_s}


def _log_tables(tables, description, artifact, figure_path, title):
    """A table pair as a calibration file and its heat maps (PNG) in the active MLflow run."""
    import matplotlib.pyplot as plt
    import mlflow
    import numpy as np

    from experiments.plots import calibration_table_figure

    mlflow.log_dict({"description": description, **tables.to_dict()}, artifact)
    fig = calibration_table_figure(np.array([tables.spark_offset_deg, tables.egr_fraction]), tables.rpm_breakpoints,
                                   tables.load_breakpoints, title)
    mlflow.log_figure(fig, figure_path)
    plt.close(fig)


def _job(cfg, limit_fraction, limit_per_km, log):
    """Steps 1-5 of the module docstring; returns (metrics, summary, tables and their descriptions)."""
    from pmodes import drive
    from pmodes.drive.calibration_tables import CalibrationTables

    start = time.perf_counter()
    settings = drive_settings(cfg)
    cycle = calibration_cycle(cfg.cycle, cfg.simulator.duration_s)
    vehicle = _vehicle(cfg)
    base_run = drive.simulate(cycle, vehicle, settings)
    base = _totals_g(base_run.totals)
    distance_km = float(base_run.totals["distance_km"])
    limit_g = limit_per_km * distance_km if limit_per_km is not None else limit_fraction * base["no_g"]
    campaign, model, accuracy, times = _surrogate(cfg, cycle, vehicle, settings, log)
    t0 = time.perf_counter()
    try:
        baseline = drive.uniform_retard_for_no_limit(cycle, limit_g, vehicle, settings=settings,
                                                     tolerance_deg=float(cfg.baseline.tolerance_deg))
        retard = {"retard_deg": baseline.retard_deg, "fuel_g": baseline.fuel_g, "no_g": baseline.no_g,
                  "n_simulations": float(baseline.n_simulations),
                  "fuel_change_pct": 100.0 * (baseline.fuel_g / baseline.base_fuel_g - 1.0)}
        seconds_per_run = (time.perf_counter() - t0) / baseline.n_simulations
    except ValueError as exc:  # no uniform retard meets the limit: the optimiser may still
        log(f"uniform-retard baseline: {exc}")
        retard = {"retard_deg": float("nan"), "fuel_g": float("nan"), "no_g": float("nan"), "n_simulations": 2.0,
                  "fuel_change_pct": float("nan")}
        seconds_per_run = (time.perf_counter() - t0) / 2.0
    spark_lo, spark_hi = (float(v) for v in cfg.calibrate.bounds.spark_offset_deg)
    start_retard = 0.0 if retard["retard_deg"] != retard["retard_deg"] else retard["retard_deg"]
    baseline_tables = CalibrationTables.uniform(spark_offset_deg=float(min(max(-start_retard, spark_lo), spark_hi)),
                                                egr_fraction=float(cfg.calibrate.bounds.egr_fraction[0]))
    import numpy as np

    start_pair = _start_tables(cfg)
    if start_pair is None:
        start_pair = np.array([baseline_tables.spark_offset_deg, baseline_tables.egr_fraction])
    cal = _calibrate(cfg, cycle, vehicle, settings, campaign, model, limit_g, start_pair, log)
    best, sim = cal["best"], cal["simulated"]
    wall_s = time.perf_counter() - start
    metrics = {"base/fuel_g": base["fuel_g"], "base/no_g": base["no_g"], "base/co_g": base["co_g"],
               "base/distance_km": distance_km, "limit/no_g": limit_g,
               **{f"uniform_retard/{k}": v for k, v in retard.items()},
               **{f"surrogate/{k}": v for k, v in accuracy.items()},
               "calibrated/fuel_g_predicted": float(best.totals_g[0]),
               "calibrated/no_g_predicted": float(best.totals_g[1]),
               "calibrated/co_g_predicted": float(best.totals_g[2]), "calibrated/fuel_g_simulated": sim["fuel_g"],
               "calibrated/no_g_simulated": sim["no_g"], "calibrated/co_g_simulated": sim["co_g"],
               "calibrated/fuel_change_pct": 100.0 * (sim["fuel_g"] / base["fuel_g"] - 1.0),
               "calibrated/fuel_vs_uniform_retard_pct": 100.0 * (sim["fuel_g"] / retard["fuel_g"] - 1.0),
               "calibrated/no_vs_limit": sim["no_g"] / limit_g,
               "calibrated/no_prediction_error_pct": 100.0 * (best.totals_g[1] / sim["no_g"] - 1.0),
               "calibrated/fuel_prediction_error_pct": 100.0 * (best.totals_g[0] / sim["fuel_g"] - 1.0),
               "calibrated/limit_reachable": float(cal["unreachable_no_g"] is None),
               "optimiser/surrogate_evaluations": float(cal["evaluations"]),
               "optimiser/iterations": float(cal["iterations"]), "optimiser/pmodes_runs": float(cal["pmodes_runs"]),
               "optimiser/bias_corrected": float(cal["bias_corrected"]),
               "time/optimise_s": cal["optimise_s"], "time/resimulate_s": cal["simulate_s"],
               "time/pmodes_run_s": seconds_per_run,
               **{f"time/{k}": v for k, v in times.items()},
               "time/wall_s": wall_s, "time/job_without_cold_start_s": wall_s - times["campaign_s"] - (
                   0.0 if times["surrogate_reused"] else times["fit_s"]),
               # the same optimisation on pMODES: one drive per evaluation, or finite-difference gradients
               "pmodes_instead/evaluation_runs_s": cal["evaluations"] * seconds_per_run,
               "pmodes_instead/finite_difference_s": cal["evaluations"] * (1 + best.pair.size) * seconds_per_run}
    if cal["unreachable_no_g"] is not None:
        metrics["calibrated/lowest_no_g_predicted"] = cal["unreachable_no_g"]
    if cal["first_pass"] is not None:
        fp = cal["first_pass"]
        metrics.update({"first_pass/fuel_g_predicted": float(fp["predicted"][0]),
                        "first_pass/no_g_predicted": float(fp["predicted"][1]),
                        "first_pass/fuel_g_simulated": fp["simulated"]["fuel_g"],
                        "first_pass/no_g_simulated": fp["simulated"]["no_g"]})
    summary = {"base_fuel_g": base["fuel_g"], "base_no_g": base["no_g"], "no_limit_g": limit_g,
               "cal_fuel_g_predicted": float(best.totals_g[0]), "cal_no_g_predicted": float(best.totals_g[1]),
               "cal_fuel_g_simulated": sim["fuel_g"], "cal_no_g_simulated": sim["no_g"],
               "uniform_retard_fuel_g_simulated": None if retard["fuel_g"] != retard["fuel_g"] else retard["fuel_g"],
               "surrogate_evaluations": int(cal["evaluations"]), "wall_s": wall_s}
    return metrics, summary, cycle, baseline_tables, cal


def run(cfg) -> float:
    """Run the calibration job of a composed ``calibrate.yaml`` config (module docstring)."""
    import json

    import mlflow
    from omegaconf import OmegaConf

    fraction = _check_fraction(cfg.nox_limit_fraction)
    per_km = _check_limit_per_km(cfg.get("nox_limit_g_per_km"))
    drive_settings(cfg)
    calibration_cycle(cfg.cycle, cfg.simulator.duration_s)  # unknown cycles and vehicles: refused before MLflow
    _vehicle(cfg)
    _bounds(cfg)
    _start_tables(cfg)
    client = trk.probe(cfg.tracking)  # an unreachable store fails here, before any simulation
    experiment_id = trk.get_or_create_experiment(client, cfg.tracking)
    tags = {"maltese.study": str(cfg.tracking.experiment_name), "maltese.cycle": str(cfg.cycle),
            **{str(k): str(v) for k, v in (cfg.tracking.tags or {}).items()}, **trk.git_tags()}
    if cfg.tracking.parent_run_id:
        tags["mlflow.parentRunId"] = str(cfg.tracking.parent_run_id)
    mlflow.set_tracking_uri(trk.tracking_uri(cfg.tracking))
    active = mlflow.start_run(experiment_id=experiment_id, run_name=cfg.tracking.run_name or f"calibrate-{cfg.cycle}",
                              tags=tags)

    def log(line):
        print(line, flush=True)

    with trk.finishing(active):
        resolved = OmegaConf.to_container(cfg, resolve=True)
        resolved.pop("hydra", None)
        params = trk.user_params(resolved, cfg.tracking.get("overrides") or ())
        params.update({"cycle": str(cfg.cycle), "nox_limit_fraction": str(fraction),
                       "nox_limit_g_per_km": str(per_km), "baseline.tolerance_deg": str(cfg.baseline.tolerance_deg),
                       "vehicle.vehicle_id": str(cfg.vehicle.vehicle_id), "drive.torque_control": "closed",
                       "calibrate.campaign.n_cases": str(cfg.calibrate.campaign.n_cases),
                       "calibrate.campaign.seed": str(cfg.calibrate.campaign.seed)})
        mlflow.log_params(params)
        mlflow.log_text(OmegaConf.to_yaml(resolved), "config.yaml")
        metrics, summary, cycle, baseline_tables, cal = _job(cfg, fraction, per_km, log)
        mlflow.log_metrics({k: v for k, v in metrics.items() if v == v})
        limit_g = metrics["limit/no_g"]
        if metrics["uniform_retard/retard_deg"] == metrics["uniform_retard/retard_deg"]:
            _log_tables(baseline_tables, f"uniform spark retard {metrics['uniform_retard/retard_deg']:g} deg meeting "
                        f"cycle NO <= {limit_g:.6g} g on {cycle.name}", "calibration/uniform_retard.json",
                        "figures/uniform_retard_tables.png", f"uniform retard, {cycle.name}")
        what = ("lowest cycle NO the surrogate reaches within the bounds" if cal["unreachable_no_g"] is not None
                else f"surrogate-optimised minimum fuel under cycle NO <= {limit_g:.6g} g")
        _log_tables(cal["tables"], f"{what} on {cycle.name}; re-simulated {metrics['calibrated/fuel_g_simulated']:.2f}"
                    f" g fuel, {metrics['calibrated/no_g_simulated']:.4f} g NO", "calibration/optimised.json",
                    "figures/optimised_tables.png", f"optimised tables, {cycle.name}")
        mlflow.log_dict(summary, "summary.json")
        if cal["unreachable_no_g"] is not None:
            mlflow.set_tag("maltese.limit_unreachable", "true")
            log(f"NO limit {limit_g:.4f} g cannot be met within calibrate.bounds: the lowest cycle NO the surrogate "
                f"reaches is {cal['unreachable_no_g']:.4f} g (re-simulated {metrics['calibrated/no_g_simulated']:.4f} "
                "g); those tables are reported")
        log(f"{cycle.name}: base {metrics['base/fuel_g']:.2f} g fuel, {metrics['base/no_g']:.4f} g NO; NO limit "
            f"{limit_g:.4f} g: uniform retard {metrics['uniform_retard/retard_deg']:g} deg, "
            f"{metrics['uniform_retard/fuel_g']:.2f} g fuel; optimised tables "
            f"{metrics['calibrated/fuel_g_simulated']:.2f} g fuel, {metrics['calibrated/no_g_simulated']:.4f} g NO "
            "re-simulated (predicted "
            f"{metrics['calibrated/fuel_g_predicted']:.2f} g, {metrics['calibrated/no_g_predicted']:.4f} g), "
            f"{summary['surrogate_evaluations']} surrogate evaluations, {int(metrics['optimiser/pmodes_runs'])} "
            f"pMODES re-simulation(s) (MLflow run {active.info.run_id})")
        print(json.dumps(summary), flush=True)
        return summary["cal_fuel_g_simulated"]

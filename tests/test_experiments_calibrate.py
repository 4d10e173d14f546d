"""``python -m experiments.calibrate``: the config composes with the shared groups, run(cfg) logs the base run,
the uniform-retard baseline, the surrogate and the optimised tables to MLflow and prints the summary JSON last,
the campaign is cached, the entry point runs from another directory; bad input is refused in one line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mlflow
import numpy as np
import pytest

from experiments.calibration import SUMMARY_KEYS, run
from experiments.compose import compose_config
from pmodes import drive
from pmodes.drive import load_calibration_tables

ROOT = Path(__file__).resolve().parents[1]
#: 60 s of UDDS, a 4-case campaign and 2 epochs: a smoke run (the numbers mean nothing, the plumbing does).
TINY = ["simulator.duration_s=60", "baseline.tolerance_deg=1.0", "calibrate.campaign.n_cases=4",
        "calibrate.surrogate.model.epochs=2"]


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    base = tmp_path_factory.mktemp("calibrate")
    return {"base": base, "uri": f"sqlite:///{base}/mlruns/mlflow.db",
            "overrides": TINY + [f"tracking.uri=sqlite:///{base}/mlruns/mlflow.db",
                                 f"paths.output_dir={base / 'outputs'}", f"paths.data_dir={base / 'data'}"]}


def test_the_calibrate_config_shares_the_groups_of_the_runner():
    cfg = compose_config(["nox_limit_fraction=0.7"], config_name="calibrate")
    runner = compose_config()
    assert cfg.cycle == "udds" and cfg.nox_limit_fraction == 0.7
    for group in ("paths", "vehicle"):
        assert cfg[group] == runner[group]
    assert cfg.simulator.engine == runner.simulator.engine and cfg.simulator.fuelling_protocol == "validated"
    assert cfg.tracking.uri == runner.tracking.uri and cfg.tracking.experiment_name == "calibrate"


def test_run_logs_the_baseline_the_surrogate_and_the_optimised_tables(store, tmp_path, capsys):
    from pmodes.vehicle import DriveCycle, load_cycle

    fuel_g = run(compose_config(store["overrides"] + ["nox_limit_fraction=0.8"], config_name="calibrate"))
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert tuple(summary) == SUMMARY_KEYS
    client = mlflow.MlflowClient(tracking_uri=store["uri"])
    experiment = client.get_experiment_by_name("calibrate")
    (r,) = client.search_runs([experiment.experiment_id])
    m = r.data.metrics
    assert r.info.status == "FINISHED" and fuel_g == pytest.approx(m["calibrated/fuel_g_simulated"])
    assert summary["cal_fuel_g_simulated"] == fuel_g and summary["base_no_g"] == pytest.approx(m["base/no_g"])
    assert m["limit/no_g"] == pytest.approx(0.8 * m["base/no_g"]) == pytest.approx(summary["no_limit_g"])
    assert m["uniform_retard/no_g"] <= m["limit/no_g"] and m["uniform_retard/retard_deg"] > 0.0
    assert r.data.params["nox_limit_fraction"] == "0.8" and r.data.params["drive.torque_control"] == "closed"
    assert m["time/campaign_reused"] == 0.0 and summary["surrogate_evaluations"] >= 1
    # fuel-cut-off seconds add nothing, so a case's rows sum to pMODES' own cycle totals
    assert m["surrogate/test/row_sum_vs_total_max_pct"] < 1e-6
    path = client.download_artifacts(r.info.run_id, "calibration/uniform_retard.json", str(tmp_path))
    tables = load_calibration_tables(path)
    assert tables.shape == (8, 8)
    assert {v for row in tables.spark_offset_deg for v in row} == {-m["uniform_retard/retard_deg"]}
    assert json.loads(Path(path).read_text())["description"].startswith("uniform spark retard")
    # the optimised tables: within the bounds and steps, and pMODES on the file gives the logged totals
    optimised = load_calibration_tables(client.download_artifacts(r.info.run_id, "calibration/optimised.json",
                                                                  str(tmp_path)))
    spark, egr = np.array(optimised.spark_offset_deg), np.array(optimised.egr_fraction)
    assert -10.0 - 1e-9 <= spark.min() and spark.max() <= 6.0 + 1e-9 and -1e-12 <= egr.min() <= egr.max() <= 0.15
    for table, step in ((spark, 3.0), (egr, 0.03)):
        assert max(np.abs(np.diff(table, axis=0)).max(), np.abs(np.diff(table, axis=1)).max()) <= step * 1.001
    full = load_cycle("udds")
    cycle = DriveCycle(name="udds[:60s]", time_s=full.time_s[:61], speed_mps=full.speed_mps[:61], source=full.source)
    again = drive.simulate(cycle, None, drive.DriveSettings(torque_control="closed", calibration=optimised))
    assert again.totals["no_g"] == pytest.approx(m["calibrated/no_g_simulated"], rel=1e-12)
    assert "figures/optimised_tables.png" in {a.path for a in client.list_artifacts(r.info.run_id, "figures")}


def test_a_second_run_reuses_the_cached_campaign_and_surrogate(store):
    run(compose_config(store["overrides"] + ["tracking.experiment_name=calibrate_again"], config_name="calibrate"))
    client = mlflow.MlflowClient(tracking_uri=store["uri"])
    (r,) = client.search_runs([client.get_experiment_by_name("calibrate_again").experiment_id])
    assert r.data.metrics["time/campaign_reused"] == 1.0 and r.data.metrics["time/surrogate_reused"] == 1.0


def test_a_limit_no_table_can_meet_is_reported_with_the_lowest_no_reachable(store, capsys):
    run(compose_config(store["overrides"] + ["nox_limit_g_per_km=1e-6", "tracking.experiment_name=calibrate_low"],
                       config_name="calibrate"))
    out = capsys.readouterr().out
    assert "cannot be met within calibrate.bounds: the lowest cycle NO the surrogate reaches is" in out
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["uniform_retard_fuel_g_simulated"] is None  # no uniform retard meets it either
    client = mlflow.MlflowClient(tracking_uri=store["uri"])
    (r,) = client.search_runs([client.get_experiment_by_name("calibrate_low").experiment_id])
    m = r.data.metrics
    assert m["calibrated/limit_reachable"] == 0.0 and m["calibrated/lowest_no_g_predicted"] > summary["no_limit_g"]
    # the lowest-NO tables emit less NO than the base calibration (retard and EGR both lower NO)
    assert summary["cal_no_g_simulated"] < summary["base_no_g"]


@pytest.mark.parametrize("override, message", [
    ("nox_limit_fraction=1.5", "nox_limit_fraction = 1.5 is not allowed"),
    ("simulator=diesel", "simulator.engine = 'diesel' is not allowed"),
    ("cycle=nope", "cycle = 'nope' is not allowed: unknown drive cycle"),
    ("vehicle.vehicle_id=nope", "vehicle.vehicle_id = 'nope' is not allowed"),
    ("nox_limit_g_per_km=-1", "nox_limit_g_per_km = -1 is not allowed"),
    ("calibrate.bounds.spark_step_deg=0", "calibrate.bounds.spark_offset_deg .* is not allowed"),
])
def test_bad_input_is_refused_before_any_run(store, override, message):
    with pytest.raises(ValueError, match=message):
        run(compose_config(store["overrides"] + [override], config_name="calibrate"))


def test_entry_point_runs_from_another_working_directory(store, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "OMP_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-m", "experiments.calibrate", *store["overrides"],
                          "tracking.experiment_name=calibrate_cli", "cycle=udds"], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "uniform retard" in out.stdout and "MLflow run" in out.stdout
    assert tuple(json.loads(out.stdout.strip().splitlines()[-1])) == SUMMARY_KEYS
    assert list(tmp_path.iterdir()) == []  # nothing written to the working directory
    assert list((store["base"] / "outputs" / "calibrate").iterdir())


@pytest.mark.parametrize("change, message", [
    (dict(spark_offset_deg=[[0.0] * 8] * 7), r"expected shape \(8, 8\)"),
    (dict(spark_offset_deg=[[float("nan")] + [0.0] * 7] + [[0.0] * 8] * 7), r"spark_offset_deg\[0\]\[0\] = nan"),
    (dict(spark_offset_deg=[[-15.0] * 8] * 8), r"spark_offset_deg spans \[-15, -15\], outside calibrate.bounds"),
])
def test_bad_start_tables_are_refused_before_any_run(store, tmp_path, change, message):
    tables = {**drive.CalibrationTables.uniform().to_dict(), **change}
    path = tmp_path / "start.json"
    path.write_text(json.dumps(tables))  # json writes NaN as the literal NaN, which json reads back
    with pytest.raises(ValueError, match=r"calibrate.start_tables = .* is not allowed: .*" + message):
        run(compose_config(store["overrides"] + [f"calibrate.start_tables={path}"], config_name="calibrate"))


def test_the_entry_point_refuses_bad_input_in_one_line_without_a_traceback(store, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "OMP_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-m", "experiments.calibrate", *store["overrides"], "cycle=nope"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.strip().splitlines()[-1].startswith("error: cycle = 'nope' is not allowed")

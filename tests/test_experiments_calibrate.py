"""``python -m experiments.calibrate``: the config composes with the shared groups, run(cfg) logs the base run
and the uniform-retard baseline to MLflow, the entry point runs from another directory; bad input is refused."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mlflow
import pytest

from experiments.calibration import run
from experiments.compose import compose_config
from pmodes.drive import load_calibration_tables

ROOT = Path(__file__).resolve().parents[1]
#: 120 s of UDDS: a smoke run (9 closed-loop drive runs of 120 s).
TINY = ["simulator.duration_s=120", "baseline.tolerance_deg=1.0"]


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    base = tmp_path_factory.mktemp("calibrate")
    return {"base": base, "uri": f"sqlite:///{base}/mlruns/mlflow.db",
            "overrides": TINY + [f"tracking.uri=sqlite:///{base}/mlruns/mlflow.db",
                                 f"paths.output_dir={base / 'outputs'}"]}


def test_the_calibrate_config_shares_the_groups_of_the_runner():
    cfg = compose_config(["nox_limit_fraction=0.7"], config_name="calibrate")
    runner = compose_config()
    assert cfg.cycle == "udds" and cfg.nox_limit_fraction == 0.7
    for group in ("paths", "vehicle"):
        assert cfg[group] == runner[group]
    assert cfg.simulator.engine == runner.simulator.engine and cfg.simulator.fuelling_protocol == "validated"
    assert cfg.tracking.uri == runner.tracking.uri and cfg.tracking.experiment_name == "calibrate"


def test_run_logs_the_base_run_and_the_uniform_retard_baseline(store, tmp_path):
    fuel_g = run(compose_config(store["overrides"] + ["nox_limit_fraction=0.8"], config_name="calibrate"))
    client = mlflow.MlflowClient(tracking_uri=store["uri"])
    experiment = client.get_experiment_by_name("calibrate")
    (r,) = client.search_runs([experiment.experiment_id])
    m = r.data.metrics
    assert r.info.status == "FINISHED" and fuel_g == pytest.approx(m["uniform_retard/fuel_g"])
    assert m["limit/no_g"] == pytest.approx(0.8 * m["base/no_g"])
    assert m["uniform_retard/no_g"] <= m["limit/no_g"] and m["uniform_retard/retard_deg"] > 0.0
    assert r.data.params["nox_limit_fraction"] == "0.8" and r.data.params["drive.torque_control"] == "closed"
    path = client.download_artifacts(r.info.run_id, "calibration/uniform_retard.json", str(tmp_path))
    tables = load_calibration_tables(path)
    assert tables.shape == (8, 8)
    assert {v for row in tables.spark_offset_deg for v in row} == {-m["uniform_retard/retard_deg"]}
    assert json.loads(Path(path).read_text())["description"].startswith("uniform spark retard")


@pytest.mark.parametrize("override, message", [
    ("nox_limit_fraction=1.5", "nox_limit_fraction = 1.5 is not allowed"),
    ("simulator=diesel", "simulator.engine = 'diesel' is not allowed"),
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
    assert list(tmp_path.iterdir()) == []  # nothing written to the working directory
    assert list((store["base"] / "outputs" / "calibrate").iterdir())

"""The figure notebooks executed by papermill (python -m experiments.figures) on tiny studies, and their helpers.

The study is the stand-in of tests/test_experiments_run.py (2 cases x 30 s per dataset, temporary data
directory and SQLite store): ``compare_methods`` with lm and knn, ``training_size`` with lm on 30 and 60
points, no ``transfer_learning`` runs (that notebook draws its placeholder; the table helper is tested on
its own). Every notebook must write a non-empty PNG and a PDF to a temporary figures directory. A second store
holds only what ``make run`` logs (one DNN job, here 2 epochs on the tiny data): its figures are real, not
placeholders, except the transfer figure, and no two figure files are byte-identical.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest


from test_experiments_run import TINY

from experiments import analysis
from experiments.compose import compose_config
from experiments.pipeline import run

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ["method_comparison", "times", "training_size", "transfer_learning", "scatter", "loss_curve",
           "out_of_range", "per_case_mape", "training_size_by_design"]
NOTEBOOKS = ["method_comparison", "times", "training_size", "transfer_learning", "scatter", "out_of_range",
             "accuracy"]


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    base = tmp_path_factory.mktemp("nbstudy")
    uri = f"sqlite:///{base}/mlruns/mlflow.db"
    common = TINY + [f"paths.data_dir={base / 'data'}", f"tracking.uri={uri}", f"paths.output_dir={base / 'out'}"]
    for model in ("lm", "knn"):
        run(compose_config(common + [f"model={model}", "tracking.experiment_name=compare_methods"]))
    for size in (30, 60):
        run(compose_config(common + ["model=lm", f"train_size={size}", "tracking.experiment_name=training_size"]))
    return uri


@pytest.fixture(scope="module")
def make_run_store(tmp_path_factory):
    """What ``make run`` leaves: one DNN job in the default experiment (tiny data, 2 epochs)."""
    base = tmp_path_factory.mktemp("makerun")
    uri = f"sqlite:///{base}/mlruns/mlflow.db"
    run(compose_config(TINY + [f"paths.data_dir={base / 'data'}", f"tracking.uri={uri}",
                               f"paths.output_dir={base / 'out'}", "model=dnn", "model.epochs=2",
                               "model.num_threads=1"]))
    return uri


def _run_notebooks(args, uri, figures, timeout=300):
    env = {**os.environ, "OMP_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), str(ROOT / "tests")])}
    for name in ("MLFLOW_TRACKING_URI", "MALTESE_FIGURES_DIR"):
        env.pop(name, None)  # the parameters alone must steer the notebooks
    return subprocess.run([sys.executable, "-m", "experiments.figures", "--tracking-uri", uri, "--figures-dir",
                           str(figures), "--executed-dir", str(Path(figures).parent / "executed"), *args], env=env,
                          capture_output=True, text=True, timeout=timeout, check=False, cwd=str(Path(figures).parent))


def test_every_notebook_writes_its_figures(tiny_study, tmp_path):
    figures = tmp_path / "figures"
    out = _run_notebooks([], tiny_study, figures)
    assert out.returncode == 0, out.stderr[-4000:]
    assert sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb")) == sorted(NOTEBOOKS)
    for name in FIGURES:
        png, pdf = figures / f"{name}.png", figures / f"{name}.pdf"
        assert png.is_file() and png.stat().st_size > 1000, name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and pdf.read_bytes()[:4] == b"%PDF"
    assert not list((ROOT / "notebooks").glob("*.png"))  # nothing written next to the notebooks
    assert analysis.figure_description(figures / "method_comparison.png").startswith("MLflow runs: ")
    assert analysis.figure_description(figures / "transfer_learning.png") == "placeholder"
    assert analysis.figure_description(figures / "out_of_range.png") == "placeholder"


def test_make_run_alone_gives_real_figures_and_no_duplicates(make_run_store, tmp_path):
    figures = tmp_path / "figures"
    out = _run_notebooks([], make_run_store, figures)
    assert out.returncode == 0, out.stderr[-4000:]
    (run_id,) = analysis.all_runs(make_run_store).run_id
    for name in ("scatter", "loss_curve", "method_comparison", "times", "training_size", "per_case_mape",
                 "training_size_by_design"):
        assert analysis.figure_description(figures / f"{name}.png") == f"MLflow runs: {run_id}", name
    assert analysis.figure_description(figures / "transfer_learning.png") == "placeholder"
    assert analysis.figure_description(figures / "out_of_range.png") == "placeholder"
    files = sorted(figures.glob("*.p*"))
    assert len(files) == 2 * len(FIGURES)
    digests = [hashlib.sha256(p.read_bytes()).hexdigest() for p in files]
    assert len(set(digests)) == len(digests), "two figure files are byte-identical"
    assert (tmp_path / "executed" / "scatter.ipynb").is_file()  # papermill's executed copy, with parameters
    executed = (tmp_path / "executed" / "scatter.ipynb").read_text()
    assert "injected-parameters" in executed and make_run_store in executed


def test_a_failing_notebook_fails_the_runner(tmp_path):
    import nbformat

    book = nbformat.v4.new_notebook()
    book.cells = [nbformat.v4.new_code_cell("raise RuntimeError('broken figure')")]
    path = tmp_path / "broken.ipynb"
    nbformat.write(book, path)
    out = _run_notebooks([str(path)], f"sqlite:///{tmp_path}/mlflow.db", tmp_path / "figures", timeout=120)
    assert out.returncode == 1 and "broken figure" in out.stderr, out.stderr[-3000:]


def test_study_tables_for_the_figures(tiny_study):
    assert analysis.study_runs("no-such-study", tiny_study).empty
    frame = analysis.study_runs("training_size", tiny_study)
    table = analysis.metric_by_train_points(frame, "test_1a", "mape")
    assert list(table.index) == [30, 60] and table.notna().all().all()
    assert analysis.transfer_table(analysis.tidy_metrics(frame)).empty


def test_transfer_table_pairs_before_and_after():
    rows = [("dnn", "test_2", "mape", "no_ppm", 30.0), ("dnn", "test_2_adapted", "mape", "no_ppm", 10.0),
            ("dnn", "test_2", "mape", "mean", 20.0), ("lm", "test_2", "mape", "no_ppm", 40.0),
            ("lm", "test_1a", "mape", "no_ppm", 5.0), ("lm", "test_2", "r", "no_ppm", 0.9)]
    tidy = pd.DataFrame([{"run_id": m, "model": m, "train_size": "all", "test_set": t, "metric": k, "output": o,
                          "value": v} for m, t, k, o, v in rows])
    table = analysis.transfer_table(tidy, "mape").set_index("model")
    assert list(table.output) == ["no_ppm", "no_ppm"]
    assert table.loc["dnn", "before"] == 30.0 and table.loc["dnn", "after"] == 10.0
    assert table.loc["lm", "before"] == 40.0 and pd.isna(table.loc["lm", "after"])


def test_figures_dir_and_tracking_uri_follow_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("MALTESE_FIGURES_DIR", str(tmp_path / "f"))
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "sqlite:///x.db")
    assert analysis.figures_dir() == tmp_path / "f" and (tmp_path / "f").is_dir()
    assert analysis.tracking_uri_from_env() == "sqlite:///x.db"
    monkeypatch.delenv("MALTESE_FIGURES_DIR")
    monkeypatch.delenv("MLFLOW_TRACKING_URI")
    assert analysis.tracking_uri_from_env() == analysis.default_tracking_uri()
    import matplotlib

    matplotlib.use("Agg")
    fig = analysis.placeholder_figure("nothing yet")
    paths = analysis.save_figure(fig, "x", tmp_path / "g")
    assert [p.name for p in paths] == ["x.png", "x.pdf"] and all(p.stat().st_size > 0 for p in paths)

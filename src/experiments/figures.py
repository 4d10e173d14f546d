"""``make figures``: execute the figure notebooks with papermill parameters; draw whatever the store allows.

    python -m experiments.figures                          # every notebook of notebooks/, figures to figures/
    python -m experiments.figures scatter times            # only these (names or paths)
    python -m experiments.figures --run-id 1a2b... --tracking-uri sqlite:////abs/mlflow.db --figures-dir out/

Each notebook declares its parameters in a cell tagged ``parameters`` (``tracking_uri``, ``figures_dir``,
and ``run_id`` or ``study``); papermill injects the values given here and writes the executed copy to
``outputs/notebooks/`` (``--executed-dir``). The notebooks call the functions below, which pick the runs a
figure shows:

* a study's figure (method comparison, times, training size, transfer) uses the finished runs of its study
  (``compare_methods``, ``training_size``, ``transfer_learning``) and, when the study has none, every
  finished run of the store, so the single ``make run`` job is already drawn;
* the scatter (and the loss curve) show ``run_id``, else the latest finished DNN run, else the latest run;
* a figure is a placeholder only when no run has what it needs, and then it names the command to run.

After the notebooks ran, each figure is logged (``figures/<name>.png|pdf``) to the sweep parent runs of the
runs it shows (``--no-log-to-parents`` to skip). The kernel is this interpreter; the repository's ``src`` is
put first on its ``PYTHONPATH`` so this checkout's ``experiments`` is imported.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import pandas as pd

from experiments import analysis, plots
from experiments.paths import repo_root

__all__ = ["NOTEBOOKS", "FIGURES", "default_figures_dir", "study_or_all_runs", "comparison_runs",
           "method_comparison", "times", "training_size_runs", "training_size", "transfer_runs", "transfer",
           "scatter", "loss_curve", "out_of_range_run", "out_of_range", "accuracy_run", "per_case_mape",
           "training_size_by_design", "figure_runs", "execute", "log_to_parents", "main"]

NOTEBOOKS = repo_root() / "notebooks"
# figure name -> notebook that draws it
FIGURES = {"method_comparison": "method_comparison", "times": "times", "training_size": "training_size",
           "transfer_learning": "transfer_learning", "scatter": "scatter", "loss_curve": "scatter",
           "out_of_range": "out_of_range", "per_case_mape": "accuracy", "training_size_by_design": "accuracy"}


def default_figures_dir() -> Path:
    return repo_root() / "figures"


def study_or_all_runs(study: str, uri: str | None) -> tuple[pd.DataFrame, str]:
    """The finished runs of ``study``, else of the whole store; and a phrase naming which."""
    frame = analysis.study_runs(study, uri)
    if not frame.empty:
        return frame, f"study {study}"
    return analysis.all_runs(uri), f"all finished runs (no {study} study yet)"


def comparison_runs(uri, study="compare_methods"):
    frame, source = study_or_all_runs(study, uri)
    return plots.select_runs(frame, "model"), source


def method_comparison(uri=None, study="compare_methods"):
    """Parallel coordinates of r and MAPE per model (latest run per model); placeholder when nothing is logged."""
    runs, source = comparison_runs(uri, study)
    tidy = analysis.tidy_metrics(runs) if not runs.empty else pd.DataFrame()
    if tidy.empty:
        return plots.placeholder_figure("Method comparison", "no finished runs in this MLflow store",
                                        "make run   (all models: python -m experiments.run -m "
                                        "experiment=compare_methods)")
    return plots.parallel_coordinates(tidy, runs, title=f"Method comparison: {source}")


def times(uri=None, study="compare_methods"):
    """Training and inference time bars per model (latest run per model)."""
    runs, source = comparison_runs(uri, study)
    if runs.empty or "metrics.fit_time_s" not in runs:
        return plots.placeholder_figure("Training and inference times", "no finished runs in this MLflow store",
                                        "make run   (all models: python -m experiments.run -m "
                                        "experiment=compare_methods)")
    fig = plots.times_figure(runs)
    fig.suptitle(f"Training and inference times: {source}", fontsize=10, y=1.03)
    return fig


def training_size_runs(uri, study="training_size"):
    frame, source = study_or_all_runs(study, uri)
    if frame.empty or "params.train.n_points" not in frame:
        return frame.iloc[0:0], source
    model = "dnn" if (frame.model == "dnn").any() else frame.model.value_counts().index[0]
    return plots.select_runs(frame[frame.model == model], "params.train.n_points"), source


def training_size(uri=None, study="training_size"):
    """MAPE against training points (one model: the DNN when it has runs)."""
    runs, source = training_size_runs(uri, study)
    if runs.empty:
        return plots.placeholder_figure("Training-set size", "no finished runs in this MLflow store",
                                        "make run   (the curve: python -m experiments.run -m experiment=training_size)")
    fig = plots.training_size_figure(runs, lambda f, t: analysis.metric_by_train_points(f, t, "mape"))
    fig.suptitle(f"Training-set size: {source}, model {runs.model.iloc[0]}", fontsize=10, y=1.03)
    return fig


def transfer_runs(uri, study="transfer_learning"):
    frame, source = study_or_all_runs(study, uri)
    if frame.empty:
        return frame, source
    has = [c for c in frame.columns if c.startswith("metrics.test_2")]
    if not has:
        return frame.iloc[0:0], source
    frame = frame[frame[has].notna().any(axis=1)]
    return plots.select_runs(frame, "model"), source


def transfer(uri=None, study="transfer_learning"):
    """test-data-2 MAPE before/after adaptation per model; placeholder when no run has test_2 metrics."""
    runs, source = transfer_runs(uri, study)
    table = analysis.transfer_table(analysis.tidy_metrics(runs)) if not runs.empty else pd.DataFrame()
    if table.empty:
        return plots.placeholder_figure("Transfer learning", "no run with test-data-2 metrics (test_2, "
                                        "test_2_adapted) yet", "python -m experiments.run -m experiment=transfer_learning")
    fig = plots.transfer_figure(table, runs)
    fig.suptitle(f"Transfer learning, test-data-2 before and after: {source}", fontsize=10, y=1.03)
    return fig


def _scatter_row(uri, run_id=None):
    return plots.scatter_run(analysis.all_runs(uri), run_id)


def scatter(uri=None, run_id=None):
    """Observed vs predicted of one run (see the module docstring) on each test set it logged predictions for."""
    from mlflow.tracking import MlflowClient

    row = _scatter_row(uri, run_id)
    if row is None:
        return plots.placeholder_figure("Observed vs predicted", "no finished runs in this MLflow store",
                                        "make run   (python -m experiments.run model=dnn train_size=48000)")
    client = MlflowClient(tracking_uri=uri or analysis.default_tracking_uri())
    names = sorted(Path(a.path).stem for a in client.list_artifacts(row.run_id, "predictions"))
    names = [n for n in ("test_1a", "test_1b", "test_2", "test_2_adapted") if n in names] + \
        [n for n in names if n not in ("test_1a", "test_1b", "test_2", "test_2_adapted")]
    tables = {name: analysis.predictions(row.run_id, name, uri) for name in names}
    if not tables:
        return plots.placeholder_figure("Observed vs predicted", f"run {row.run_id[:8]} logged no predictions",
                                        "make run")
    return plots.scatter_figure(tables, row)


def loss_curve(uri=None, run_id=None):
    """Per-epoch training (and validation) loss of the scatter's run, or a note when it has none (not a DNN)."""
    import matplotlib.pyplot as plt

    row = _scatter_row(uri, run_id)
    curve = analysis.loss_curve(row.run_id, uri) if row is not None else pd.DataFrame()
    if curve.empty:
        return plots.placeholder_figure("Loss curve", "no run with per-epoch train_loss steps (a DNN run logs them)",
                                        "make run   (python -m experiments.run model=dnn train_size=48000)")
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for key, colour in (("train_loss", "#1f77b4"), ("test_1a_loss", "#d62728")):
        if key in curve:
            ax.plot(curve.epoch + 1, curve[key], color=colour, marker=".", label=key)
    ax.set_yscale("log")
    ax.set_xlabel("epoch [-]")
    ax.set_ylabel("MSE on the scaled outputs [-] (log)")
    ax.set_title(f"DNN loss per epoch: {plots.run_label(row)}", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    plots.runs_footer(fig, pd.DataFrame([row]), "MLflow run shown")
    return fig


def out_of_range_run(uri=None, study="out_of_range"):
    """The latest finished run whose logged test_2 predictions carry the range flag (experiment=out_of_range)."""
    frame = analysis.all_runs(uri)
    if frame.empty or "metrics.test_2/flagged_fraction" not in frame:
        return None
    frame = frame[frame["metrics.test_2/flagged_fraction"].notna()].sort_values("start_time")
    preferred = frame[frame.get("tags.maltese.study", pd.Series(index=frame.index, dtype=object)) == study]
    frame = preferred if not preferred.empty else frame
    return frame.iloc[-1] if not frame.empty else None


def out_of_range(uri=None, study="out_of_range"):
    """test-data-2 observed vs predicted with intervals and flagged points, before and after adaptation."""
    row = out_of_range_run(uri, study)
    if row is None:
        return plots.placeholder_figure("Outside the training range", "no run with test_2 intervals and range flags",
                                        "python -m experiments.run experiment=out_of_range")
    before = analysis.predictions(row.run_id, "test_2", uri)
    try:
        after = analysis.predictions(row.run_id, "test_2_adapted", uri)
    except (OSError, KeyError, ValueError):
        after = None
    return plots.out_of_range_figure(before, after, row)


def accuracy_run(uri=None, study="accurate", run_id=None):
    """``run_id``, else the latest finished run of ``study`` (experiment=accurate), else the scatter's run."""
    if run_id:
        return _scatter_row(uri, run_id)
    frame = analysis.study_runs(study, uri)
    if not frame.empty:
        return frame.sort_values("start_time").iloc[-1]
    return _scatter_row(uri)


def per_case_mape(uri=None, study="accurate", run_id=None):
    """The MAPE of every test case alone, per output and test set (the spread a pooled MAPE hides)."""
    from mlflow.tracking import MlflowClient

    from experiments import accuracy_figures

    row = accuracy_run(uri, study, run_id)
    if row is None:
        return plots.placeholder_figure("Per-case MAPE", "no finished runs in this MLflow store",
                                        "python -m experiments.run experiment=accurate")
    client = MlflowClient(tracking_uri=uri or analysis.default_tracking_uri())
    logged = {Path(a.path).stem for a in client.list_artifacts(row.run_id, "predictions")}
    sets = [s for s in ("test_1a", "test_1b", "test_1c") if s in logged]
    if not sets:
        return plots.placeholder_figure("Per-case MAPE", f"run {row.run_id[:8]} logged no test_1* predictions",
                                        "python -m experiments.run experiment=accurate")
    tables = {s: analysis.per_case_mape(row.run_id, s, uri) for s in sets}
    pooled = {s: {o: row.get(f"metrics.{s}/mape/{o}") for o in tables[s]["output"].unique()} for s in sets}
    fig = accuracy_figures.plot_per_case_mape(tables, pooled=pooled,
                                              title=f"MAPE of each test case (black: median; red: pooled): "
                                                    f"{plots.run_label(row)}")
    plots.runs_footer(fig, pd.DataFrame([row]), "MLflow run shown")
    return fig


def training_size_by_design(uri=None, study="training_size"):
    """MAPE against training points, one curve per training design (paper and case-rich), test_1a."""
    from experiments import accuracy_figures

    frame, source = study_or_all_runs(study, uri)
    runs = frame.iloc[0:0]
    if not frame.empty and "params.train.n_points" in frame:
        model = "dnn" if (frame.model == "dnn").any() else frame.model.value_counts().index[0]
        frame = frame[frame.model == model].copy()
        # the latest run per (design, size): both designs have runs of every size
        frame["_design_points"] = (frame.get("tags.maltese.design", pd.Series(index=frame.index, dtype=object))
                                   .fillna("train-data-1") + "/" + frame["params.train.n_points"].astype(str))
        runs = plots.select_runs(frame, "_design_points")
    curves = analysis.metric_by_train_points_by_design(runs, "test_1a", "mape") if not runs.empty else {}
    if not curves:
        return plots.placeholder_figure("Training-set size by design", "no finished runs in this MLflow store",
                                        "python -m experiments.run -m experiment=training_size "
                                        "sampling=paper,case_rich")
    fig = accuracy_figures.plot_training_size_by_design(curves, "test_1a")
    fig.suptitle(f"test_1a MAPE by training points and design: {source}, model {runs.model.iloc[0]}", fontsize=9,
                 y=1.04)
    plots.runs_footer(fig, runs)
    return fig


def figure_runs(name: str, uri=None, run_id=None) -> pd.DataFrame:
    """The runs figure ``name`` shows (for logging it to their sweep parents)."""
    if name in ("method_comparison", "times"):
        return comparison_runs(uri)[0]
    if name in ("training_size", "training_size_by_design"):
        return training_size_runs(uri)[0]
    if name == "per_case_mape":
        row = accuracy_run(uri, run_id=run_id)
        return pd.DataFrame([row]) if row is not None else pd.DataFrame(columns=["run_id", "parent_run_id"])
    if name == "transfer_learning":
        return transfer_runs(uri)[0]
    row = out_of_range_run(uri) if name == "out_of_range" else _scatter_row(uri, run_id)
    return pd.DataFrame([row]) if row is not None else pd.DataFrame(columns=["run_id", "parent_run_id"])


def log_to_parents(names, uri, figures_dir: Path, run_id=None) -> dict[str, list[str]]:
    """Log ``figures_dir/<name>.png|pdf`` under ``figures/`` of each sweep parent of the runs each figure shows."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri or analysis.default_tracking_uri())
    logged: dict[str, list[str]] = {}
    for name in names:
        runs = figure_runs(name, uri, run_id)
        parents = sorted({p for p in runs.get("parent_run_id", pd.Series(dtype=object)).dropna() if p})
        for parent in parents:
            for suffix in (".png", ".pdf"):
                path = figures_dir / f"{name}{suffix}"
                if path.is_file():
                    client.log_artifact(parent, str(path), "figures")
                    logged.setdefault(parent, []).append(path.name)
    return logged


def _resolve(names):
    if not names:
        found = sorted(NOTEBOOKS.glob("*.ipynb"))
        if not found:
            raise SystemExit(f"no notebooks in {NOTEBOOKS}")
        return found
    paths = []
    for name in names:
        path = Path(name)
        if not path.suffix:
            path = NOTEBOOKS / f"{name}.ipynb"
        if not path.is_file():
            raise SystemExit(f"no notebook {path}")
        paths.append(path.resolve())
    return paths


def execute(path: Path, parameters: dict, executed_dir: Path, timeout: int = 600) -> Path:
    """Run one notebook with papermill (only the parameters it declares); raise on a failing cell."""
    import papermill as pm

    declared = set(pm.inspect_notebook(str(path)))
    given = {k: v for k, v in parameters.items() if k in declared}
    executed_dir.mkdir(parents=True, exist_ok=True)
    out = executed_dir / path.name
    pm.execute_notebook(str(path), str(out), parameters=given, kernel_name="python3", cwd=str(path.parent),
                        progress_bar=False, log_output=False, execution_timeout=timeout,
                        # the kernel's start-up warning about unencrypted local TCP is noise here (127.0.0.1)
                        extra_arguments=["--IPKernelApp.log_level=ERROR"])
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments.figures", description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="*", help="names (scatter) or paths; default all of notebooks/")
    parser.add_argument("--tracking-uri", default=None, help="MLflow store (default the project's, as make run)")
    parser.add_argument("--figures-dir", type=Path, default=None, help="PNG + PDF go here (default figures/)")
    parser.add_argument("--run-id", default=None, help="the run of the scatter and loss-curve figures")
    parser.add_argument("--executed-dir", type=Path, default=None,
                        help="executed notebooks (default outputs/notebooks/)")
    parser.add_argument("--timeout", type=int, default=600, help="seconds per cell")
    parser.add_argument("--no-log-to-parents", action="store_true",
                        help="do not log the figures to the sweep parent runs of the runs they show")
    args = parser.parse_args(argv)
    from papermill.exceptions import PapermillExecutionError

    uri = args.tracking_uri or analysis.default_tracking_uri()
    figures_dir = (args.figures_dir or default_figures_dir()).resolve()
    executed = (args.executed_dir or repo_root() / "outputs" / "notebooks").resolve()
    src = str(repo_root() / "src")
    os.environ["PYTHONPATH"] = os.pathsep.join([src, *filter(None, [os.environ.get("PYTHONPATH")])])
    os.environ.setdefault("MPLBACKEND", "Agg")
    params = {"tracking_uri": uri, "figures_dir": str(figures_dir), "run_id": args.run_id}
    drawn = []
    for path in _resolve(args.notebooks):
        start = time.perf_counter()
        try:
            execute(path, params, executed, args.timeout)
        except PapermillExecutionError as err:
            print(f"FAILED {path.name}: {err.ename}: {err.evalue}\n{''.join(err.traceback)[-3000:]}", file=sys.stderr)
            return 1
        drawn += [n for n, book in FIGURES.items() if book == path.stem]
        print(f"ok {path.name} ({time.perf_counter() - start:.1f} s)", flush=True)
    print(f"figures: {figures_dir}  (executed notebooks: {executed})")
    if not args.no_log_to_parents:
        for parent, files in log_to_parents(drawn, uri, figures_dir, args.run_id).items():
            print(f"logged {len(files)} figure files to sweep parent run {parent}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

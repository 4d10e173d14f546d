"""Read-only helpers for notebooks and figures: query MLflow by experiment and tag, return tidy tables.

They never train or simulate. Every function takes ``tracking_uri`` (default: the configured local store,
``sqlite:///<repo>/mlruns/mlflow.db``) and uses its own ``MlflowClient``, so the process-wide MLflow URI is
left alone.

* :func:`runs` - one row per job run of an experiment (sweep parent runs left out unless asked), with
  ``run_id, run_name, status, parent_run_id, model, train_size`` and every metric (``metrics.``) and
  param (``params.``) as columns; filter on tags (``{"maltese.model": "DNNRegressor"}``).
* :func:`tidy_metrics` - long table ``run_id, model, train_size, test_set, metric, output, value`` from
  the ``<test set>/<metric>/<output>`` metrics (the parallel-coordinate plots).
* :func:`metric_table` - ``index`` (model or train_size) x outputs for one test set and metric.
* :func:`timings` - fit and inference times per run (the paper's bar plots).
* :func:`predictions` - the observed/predicted table of a run and test set (the scatter plots).
* :func:`sweep_runs` - the job runs under one sweep's parent run.
* :func:`study_runs` - the finished job runs of a study, an empty table when the study does not exist.
* :func:`all_runs` - the finished job runs of every experiment in the store (what ``make figures`` falls
  back to when a study has no runs: the single ``make run`` job is drawn too).
* :func:`loss_curve` - the per-epoch ``train_loss`` / ``test_1a_loss`` steps of a run.
* :func:`metric_by_train_points` - ``train.n_points`` x outputs (the training-size figure).
* :func:`transfer_table` - ``model, output, before, after`` on test-data-2 (the transfer-learning figure).
* :func:`per_case_mape` - one row per test case and output: the MAPE of that case alone, from a run's
  prediction file (the per-case spread figure, :func:`experiments.accuracy_figures.plot_per_case_mape`).
* :func:`metric_by_train_points_by_design` - :func:`metric_by_train_points` per training design
  (``maltese.design`` tag: train-data-1 = the paper, train-case-rich), the two training-size curves.
* :func:`tracking_uri_from_env`, :func:`figures_dir`, :func:`save_figure` - what the notebooks share:
  ``$MLFLOW_TRACKING_URI`` (default the project store), ``$MALTESE_FIGURES_DIR`` (default
  ``<repo>/figures``), and one PNG + one PDF per figure; :func:`placeholder_figure` for a study with no runs.
"""

from __future__ import annotations

import contextlib

import pandas as pd

__all__ = ["default_tracking_uri", "runs", "tidy_metrics", "metric_table", "timings", "predictions", "sweep_runs",
           "study_runs", "metric_by_train_points", "transfer_table", "per_case_mape",
           "metric_by_train_points_by_design", "tracking_uri_from_env", "figures_dir", "save_figure",
           "placeholder_figure", "all_runs", "loss_curve", "figure_description"]

_RUN_COLUMNS = ["run_id", "run_name", "status", "parent_run_id", "model", "train_size", "experiment_id", "start_time"]


def default_tracking_uri() -> str:
    from experiments.paths import repo_root

    return f"sqlite:///{repo_root() / 'mlruns' / 'mlflow.db'}"


def _client(tracking_uri):
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=tracking_uri or default_tracking_uri())


def _quote(value: str) -> str:
    return "'" + str(value).replace("'", "\\'") + "'"


def _frame(found) -> pd.DataFrame:
    rows = []
    for r in found:
        tags = r.data.tags
        row = {"run_id": r.info.run_id, "run_name": r.info.run_name, "status": r.info.status,
               "parent_run_id": tags.get("mlflow.parentRunId"), "model": tags.get("maltese.model"),
               "train_size": tags.get("maltese.train_size"), "experiment_id": r.info.experiment_id,
               "start_time": pd.to_datetime(r.info.start_time, unit="ms")}
        row.update({f"metrics.{k}": v for k, v in r.data.metrics.items()})
        row.update({f"params.{k}": v for k, v in r.data.params.items()})
        row.update({f"tags.{k}": v for k, v in tags.items()})
        rows.append(row)
    return pd.DataFrame(rows, columns=None if rows else _RUN_COLUMNS)


def _search(client, experiment_ids, filter_string):
    found, token = [], None
    while True:
        page = client.search_runs(experiment_ids, filter_string=filter_string, max_results=1000, page_token=token)
        found.extend(page)
        token = page.token
        if not token:
            return found


def runs(experiment: str, tracking_uri: str | None = None, tags: dict | None = None,
         include_sweeps: bool = False, status: str | None = None) -> pd.DataFrame:
    """Job runs of MLflow experiment ``experiment`` (a study), optionally filtered by tags and status."""
    client = _client(tracking_uri)
    exp = client.get_experiment_by_name(experiment)
    if exp is None:
        raise KeyError(f"no MLflow experiment {experiment!r} in {client.tracking_uri}")
    clauses = [f"tags.`{k}` = {_quote(v)}" for k, v in (tags or {}).items()]
    if status:
        clauses.append(f"attributes.status = {_quote(status)}")
    frame = _frame(_search(client, [exp.experiment_id], " and ".join(clauses)))
    if not include_sweeps and "tags.maltese.sweep" in frame:
        frame = frame[frame["tags.maltese.sweep"] != "true"]
    return frame.sort_values("start_time").reset_index(drop=True)


def tidy_metrics(frame: pd.DataFrame) -> pd.DataFrame:
    """Long table of the per-output metrics ``<test set>/<metric>/<output>`` of ``runs(...)``."""
    rows = []
    for _, run in frame.iterrows():
        for column, value in run.items():
            if not str(column).startswith("metrics.") or pd.isna(value):
                continue
            parts = column[len("metrics."):].split("/")
            if len(parts) != 3 or not parts[0].startswith("test_"):
                continue
            test_set, metric, output = parts
            rows.append({"run_id": run["run_id"], "model": run["model"], "train_size": run["train_size"],
                         "test_set": test_set, "metric": metric, "output": output, "value": float(value)})
    return pd.DataFrame(rows, columns=["run_id", "model", "train_size", "test_set", "metric", "output", "value"])


def metric_table(tidy: pd.DataFrame, test_set: str, metric: str, index: str = "model",
                 include_mean: bool = False) -> pd.DataFrame:
    """``index`` x output table of ``metric`` on ``test_set`` (last run wins for duplicate index values)."""
    part = tidy[(tidy.test_set == test_set) & (tidy.metric == metric)]
    if not include_mean:
        part = part[~part.output.isin(["mean", "min", "max"])]
    if part.empty:
        raise KeyError(f"no {metric!r} metrics for test set {test_set!r}")
    return part.pivot_table(index=index, columns="output", values="value", aggfunc="last")


def timings(frame: pd.DataFrame) -> pd.DataFrame:
    """``run_id, model, train_size, fit_time_s, predict_time_s, predict_time_us_per_config`` per run."""
    out = frame[["run_id", "model", "train_size"]].copy()
    for name in ("fit_time_s", "predict_time_s", "predict_time_us_per_config"):
        out[name] = frame.get(f"metrics.{name}")
    return out


def predictions(run_id: str, test_set: str, tracking_uri: str | None = None) -> pd.DataFrame:
    """The ``predictions/<test_set>.csv`` artifact of a run: case_id, observed_<output>, predicted_<output>."""
    import tempfile

    client = _client(tracking_uri)
    with tempfile.TemporaryDirectory() as tmp:
        path = client.download_artifacts(run_id, f"predictions/{test_set}.csv", tmp)
        return pd.read_csv(path)


def sweep_runs(parent_run_id: str, tracking_uri: str | None = None) -> pd.DataFrame:
    """Job runs whose ``mlflow.parentRunId`` is ``parent_run_id``."""
    client = _client(tracking_uri)
    parent = client.get_run(parent_run_id)
    found = _search(client, [parent.info.experiment_id], f"tags.`mlflow.parentRunId` = {_quote(parent_run_id)}")
    return _frame(found).sort_values("start_time").reset_index(drop=True)


def study_runs(experiment: str, tracking_uri: str | None = None, tags: dict | None = None,
               status: str = "FINISHED") -> pd.DataFrame:
    """Job runs of ``experiment`` with ``status`` (default: finished); an empty table (``runs`` columns) when
    the study does not exist."""
    try:
        return runs(experiment, tracking_uri, tags=tags, status=status)
    except KeyError:
        return pd.DataFrame(columns=_RUN_COLUMNS)


def all_runs(tracking_uri: str | None = None, status: str | None = "FINISHED") -> pd.DataFrame:
    """Job runs of every (active) experiment of the store, sweep parents left out; ``runs`` columns."""
    client = _client(tracking_uri)
    ids = [e.experiment_id for e in client.search_experiments()]
    if not ids:
        return pd.DataFrame(columns=_RUN_COLUMNS)
    clause = f"attributes.status = {_quote(status)}" if status else ""
    frame = _frame(_search(client, ids, clause))
    if frame.empty:
        return frame
    if "tags.maltese.sweep" in frame:
        frame = frame[frame["tags.maltese.sweep"] != "true"]
    return frame.sort_values("start_time").reset_index(drop=True)


def loss_curve(run_id: str, tracking_uri: str | None = None) -> pd.DataFrame:
    """``epoch, train_loss[, test_1a_loss]`` of a run (the per-epoch metric steps a DNN fit logs)."""
    client = _client(tracking_uri)
    columns = {}
    for key in ("train_loss", "test_1a_loss"):
        history = client.get_metric_history(run_id, key)
        if history:
            columns[key] = pd.Series({m.step: m.value for m in history})
    if not columns:
        return pd.DataFrame(columns=["epoch", "train_loss"])
    return pd.DataFrame(columns).rename_axis("epoch").reset_index()


def metric_by_train_points(frame: pd.DataFrame, test_set: str = "test_1a", metric: str = "mape") -> pd.DataFrame:
    """``train.n_points`` (int, ascending) x output table of ``metric`` on ``test_set`` (last run wins)."""
    if "params.train.n_points" not in frame:
        raise KeyError("no params.train.n_points in these runs")
    tidy = tidy_metrics(frame)
    points = dict(zip(frame["run_id"], frame["params.train.n_points"].astype(int)))
    tidy = tidy.assign(n_points=tidy["run_id"].map(points))
    return metric_table(tidy, test_set, metric, index="n_points").sort_index()


def transfer_table(tidy: pd.DataFrame, metric: str = "mape") -> pd.DataFrame:
    """``model, output, before, after``: ``metric`` on ``test_2`` and ``test_2_adapted`` (per-output rows only).

    Models with only one of the two are kept with NaN for the other; empty when no run has either.
    """
    columns = ["model", "output", "before", "after"]
    part = tidy[(tidy.metric == metric) & tidy.test_set.isin(["test_2", "test_2_adapted"])
                & ~tidy.output.isin(["mean", "min", "max"])]
    if part.empty:
        return pd.DataFrame(columns=columns)
    wide = part.pivot_table(index=["model", "output"], columns="test_set", values="value", aggfunc="last")
    wide = wide.reindex(columns=["test_2", "test_2_adapted"]).rename(columns={"test_2": "before",
                                                                              "test_2_adapted": "after"})
    return wide.reset_index()[columns]


def per_case_mape(run_id: str, test_set: str, tracking_uri: str | None = None, frame: pd.DataFrame | None = None
                  ) -> pd.DataFrame:
    """``case_id, output, mape, n_points``: the MAPE [%] of every case of ``test_set`` alone, per output.

    Read from the run's ``predictions/<test_set>.csv`` (or ``frame``, a table of that shape). The spread of
    these numbers over the cases (64 in test-data-1c) is what a single pooled MAPE hides.
    """
    table = predictions(run_id, test_set, tracking_uri) if frame is None else frame
    outputs = [c[len("observed_"):] for c in table.columns if c.startswith("observed_")]
    rows = []
    for case_id, part in table.groupby("case_id", sort=False):
        for name in outputs:
            obs, pred = part[f"observed_{name}"].to_numpy(), part[f"predicted_{name}"].to_numpy()
            mape = float(100.0 * (abs(pred - obs) / abs(obs)).mean())
            rows.append({"case_id": int(case_id), "output": name, "mape": mape, "n_points": len(part)})
    return pd.DataFrame(rows, columns=["case_id", "output", "mape", "n_points"])


def metric_by_train_points_by_design(frame: pd.DataFrame, test_set: str = "test_1a", metric: str = "mape"
                                     ) -> dict:
    """``{design: metric_by_train_points(...)}`` over the runs of each training design (``maltese.design``).

    Runs logged before the tag existed count as ``train-data-1`` (the paper's design was the only one).
    """
    if frame.empty:
        return {}
    designs = frame.get("tags.maltese.design", pd.Series(index=frame.index, dtype=object)).fillna("train-data-1")
    out = {}
    for design in sorted(designs.unique()):
        with contextlib.suppress(KeyError):
            out[design] = metric_by_train_points(frame[designs == design], test_set, metric)
    return out


def tracking_uri_from_env() -> str:
    """``$MLFLOW_TRACKING_URI`` when set (and not empty), else :func:`default_tracking_uri`."""
    import os

    return os.environ.get("MLFLOW_TRACKING_URI") or default_tracking_uri()


def figures_dir():
    """``$MALTESE_FIGURES_DIR`` when set, else ``<repo>/figures``; created if missing."""
    import os
    from pathlib import Path

    from experiments.paths import repo_root

    path = Path(os.environ.get("MALTESE_FIGURES_DIR") or repo_root() / "figures")
    path.mkdir(parents=True, exist_ok=True)
    return path


def save_figure(fig, name: str, directory=None) -> list:
    """Save ``fig`` as ``<directory>/<name>.png`` (150 dpi) and ``.pdf``; returns the two paths."""
    from pathlib import Path

    directory = Path(directory) if directory is not None else figures_dir()
    directory.mkdir(parents=True, exist_ok=True)
    paths = [directory / f"{name}.png", directory / f"{name}.pdf"]
    # what the figure shows, machine-readable in the files (tests and scripts tell placeholders apart)
    about = "placeholder" if getattr(fig, "maltese_placeholder", False) else \
        "MLflow runs: " + ",".join(getattr(fig, "maltese_runs", []) or ["unknown"])
    fig.savefig(paths[0], dpi=150, bbox_inches="tight", metadata={"Description": about})
    fig.savefig(paths[1], bbox_inches="tight", metadata={"Subject": about})
    return paths


def figure_description(png_path) -> str:
    """The ``Description`` :func:`save_figure` wrote into a PNG (``placeholder`` or ``MLflow runs: <ids>``)."""
    from PIL import Image

    with Image.open(png_path) as image:
        return image.text.get("Description", "")


def placeholder_figure(message: str, figsize=(6.0, 2.5)):
    """A figure that only says ``message`` (a study with no runs yet), so every notebook still saves a file."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=figsize)
    ax.text(0.5, 0.5, message, ha="center", va="center", wrap=True)
    ax.set_axis_off()
    fig.maltese_placeholder = True
    return fig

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
"""

from __future__ import annotations

import pandas as pd

__all__ = ["default_tracking_uri", "runs", "tidy_metrics", "metric_table", "timings", "predictions", "sweep_runs"]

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

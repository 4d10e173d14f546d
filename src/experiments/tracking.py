"""MLflow tracking: the store, the experiment of a study, one run per job and one parent run per sweep.

* The tracking URI comes from ``tracking.uri`` (default ``sqlite:///<repo>/mlruns/mlflow.db``). New
  experiments of a SQLite store keep their artifacts in ``artifacts/`` next to the database (not in
  MLflow's cwd-relative default); other stores use the server's default unless
  ``tracking.artifact_location`` is set.
* :func:`probe` reaches the store before anything is simulated or trained and raises
  :class:`TrackingUnavailableError` if it cannot. A SQLite store's folder and file are checked for writing
  first: MLflow would otherwise retry a read-only database for minutes before it gives up.
* :func:`get_or_create_experiment` never calls ``mlflow.set_experiment``: concurrent creations race
  (mlflow #979, #10334), so the creation is tried once and a lost race falls back to the lookup. In a
  multirun, :class:`MLflowSweepCallback` creates the experiment and the parent run in the launching
  process before any job starts and hands the parent's id to the jobs through ``$MALTESE_MLFLOW_PARENT_RUN_ID``
  (same process or forked/spawned workers) and ``<sweep dir>/mlflow_parent.json`` (Slurm jobs via
  submitit on a shared file system). Jobs set ``mlflow.parentRunId`` on their runs. When the sweep ends,
  :func:`summarize_sweep` copies the best job's metrics onto the parent and tags it with that job's run id
  (``maltese.best_run_id``; the parent's note links to it).
* :func:`user_params` - the params a run logs: what the user set (the Hydra overrides) plus the model's
  hyper-parameters and the study's dataset, seed and size; no paths, no tracking settings, no ``None``.
  The full resolved config is the run's ``config.yaml`` artifact.
* :func:`git_tags` - ``mlflow.source.git.commit`` and ``maltese.git_dirty`` (uncommitted changes).
* :func:`register_best` - register the best job model of a sweep parent (or any run's model) as
  ``maltese-surrogate`` (``tracking.register_model=true`` does it at the end of a run or a sweep).
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import tempfile
import time
from pathlib import Path
from urllib.parse import unquote, urlparse

from hydra.experimental.callback import Callback

__all__ = ["TrackingUnavailableError", "PARENT_ENV", "PARENT_FILE", "tracking_uri", "artifact_location",
           "probe", "get_or_create_experiment", "find_parent_run_id", "MLflowSweepCallback",
           "flatten_params", "user_params", "git_tags", "best_child", "summarize_sweep", "register_best", "finishing",
           "REGISTERED_MODEL_NAME"]

PARENT_ENV = "MALTESE_MLFLOW_PARENT_RUN_ID"
PARENT_FILE = "mlflow_parent.json"
SWEEP_TAG = "maltese.sweep"
REGISTERED_MODEL_NAME = "maltese-surrogate"
# config sections whose values describe the machine, not the experiment (kept in config.yaml only)
_NOT_PARAMS = ("paths", "tracking", "hydra")


class TrackingUnavailableError(RuntimeError):
    """The MLflow tracking URI cannot be reached or written."""


def tracking_uri(tracking) -> str:
    uri = str(tracking.uri)
    if not uri or uri == "???":
        raise TrackingUnavailableError("tracking.uri is not set (tracking=server needs tracking.uri=http://...)")
    return uri


def _sqlite_path(uri: str) -> Path | None:
    """The database file of a SQLite URI (SQLAlchemy: ``sqlite:///rel.db`` relative, ``sqlite:////abs.db``)."""
    if not uri.startswith("sqlite:"):
        return None
    path = unquote(urlparse(uri).path)
    path = path[1:] if path.startswith("/") else path
    return Path(path) if path and path != ":memory:" else None


def artifact_location(tracking) -> str | None:
    """Artifact root for new experiments (see the module docstring); local stores add ``/<experiment>``."""
    if tracking.artifact_location:
        location = str(tracking.artifact_location)
        return Path(location).resolve().as_uri() if "://" not in location else location
    db = _sqlite_path(tracking_uri(tracking))
    return (db.parent / "artifacts").resolve().as_uri() if db is not None else None


@contextlib.contextmanager
def _http_limits(timeout_s: float):
    # MLflow's REST client retries with backoff for minutes by default; a probe must fail fast.
    saved = {k: os.environ.get(k) for k in ("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "MLFLOW_HTTP_REQUEST_TIMEOUT")}
    os.environ["MLFLOW_HTTP_REQUEST_MAX_RETRIES"] = "0"
    os.environ["MLFLOW_HTTP_REQUEST_TIMEOUT"] = str(max(1, int(timeout_s)))
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def _check_sqlite_writable(db: Path, uri: str) -> None:
    """Raise TrackingUnavailableError at once if SQLite could not write ``db`` (its folder holds the journal)."""
    folder = db.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".mlflow-write-test-"):
            pass
        if db.exists():
            with open(db, "r+b"):
                pass
    except OSError as exc:
        what = db if db.exists() and folder.is_dir() and os.access(folder, os.W_OK) else folder
        raise TrackingUnavailableError(
            f"the SQLite MLflow store {db} of tracking.uri={uri!r} is not writable ({what}: "
            f"{exc.strerror or exc}); nothing was simulated or trained. Set tracking.uri=sqlite:///<a writable "
            f"folder>/mlflow.db (or tracking.uri=http://... for a server), or make {folder} writable.") from exc


def probe(tracking):
    """Connect to the store (creating a local SQLite file); return an ``MlflowClient``.

    Raises TrackingUnavailableError naming the URI and the cause; for a SQLite store whose folder or file
    cannot be written, at once (before MLflow's retries).
    """
    from mlflow.tracking import MlflowClient

    uri = tracking_uri(tracking)
    db = _sqlite_path(uri)
    if db is not None:
        _check_sqlite_writable(db, uri)
    try:
        client = MlflowClient(tracking_uri=uri)
        with _http_limits(float(tracking.probe_timeout_s)):
            client.search_experiments(max_results=1)
    except Exception as exc:
        raise TrackingUnavailableError(f"MLflow tracking URI {uri!r} is unreachable ({type(exc).__name__}: "
                                       f"{str(exc).splitlines()[0] if str(exc) else ''}); nothing was simulated or "
                                       "trained. Set tracking.uri=... to a reachable store.") from exc
    return client


# The MLflow 3 UI shows an experiment with this tag as model training (runs, model metrics), not GenAI traces.
EXPERIMENT_KIND = {"mlflow.experimentKind": "custom_model_development"}


def _mark_kind(client, experiment) -> None:
    with contextlib.suppress(Exception):
        if (experiment.tags or {}).get("mlflow.experimentKind") is None:
            for key, value in EXPERIMENT_KIND.items():
                client.set_experiment_tag(experiment.experiment_id, key, value)


def get_or_create_experiment(client, tracking) -> str:
    """Id of experiment ``tracking.experiment_name``, created if missing (race-safe, no set_experiment)."""
    name = str(tracking.experiment_name)
    found = client.get_experiment_by_name(name)
    if found is not None:
        if found.lifecycle_stage == "deleted":
            raise TrackingUnavailableError(f"MLflow experiment {name!r} is deleted; restore it or choose another "
                                           "tracking.experiment_name")
        _mark_kind(client, found)
        return found.experiment_id
    try:
        location = artifact_location(tracking)
        if location is not None and not tracking.artifact_location:
            location = f"{location}/{name}"  # one artifact folder per experiment (study) in the local store
        return client.create_experiment(name, artifact_location=location, tags=dict(EXPERIMENT_KIND))
    except Exception:
        found = client.get_experiment_by_name(name)  # another job created it first
        if found is None:
            raise
        return found.experiment_id


def find_parent_run_id(tracking, sweep_dir: str | None) -> str | None:
    """Parent run of a job: ``tracking.parent_run_id``, else (multirun only) the env var or the sweep file."""
    if tracking.parent_run_id:
        return str(tracking.parent_run_id)
    if sweep_dir is None:
        return None
    if os.environ.get(PARENT_ENV):
        return os.environ[PARENT_ENV]
    with contextlib.suppress(OSError, ValueError, KeyError):
        return json.loads((Path(sweep_dir) / PARENT_FILE).read_text())["run_id"]
    return None


def flatten_params(node, prefix: str = "", max_len: int = 500) -> dict[str, str]:
    """``{"model.epochs": "50", ...}`` from a nested plain dict; values cut to ``max_len`` characters."""
    out = {}
    for key, value in node.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value:
            out.update(flatten_params(value, name + ".", max_len))
        else:
            text = json.dumps(value) if isinstance(value, (list, dict)) else str(value)
            out[name] = text if len(text) <= max_len else text[: max_len - 3] + "..."
    return out


def _lookup(node, dotted: str):
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _is_path_value(value) -> bool:
    text = str(value)
    return text.startswith(("/", "~")) or "://" in text or (len(text) > 2 and text[1:3] in (":\\", ":/"))


def user_params(resolved: dict, overrides=(), max_len: int = 500) -> dict[str, str]:
    """Params of a run: the overrides the user gave plus the hyper-parameters that define the experiment.

    ``resolved``: the resolved config as a plain dict; ``overrides``: Hydra override strings (``model=dnn``,
    ``model.epochs=5``, ``+tracking.tags.x=y``). Logged: a group choice by its option name (``model: dnn``),
    a key override by its resolved value, then every ``model.*``, ``dataset.*``, ``simulator.*`` and ``sampling.*``
    value (the design: ``sampling.seconds_per_case`` ...),
    ``seed``, ``train_size``, ``objective`` and, when enabled, ``transfer.*``. Left out: ``paths.*``,
    ``tracking.*``, ``None`` values and absolute paths or URIs (all of them are in ``config.yaml``).
    """
    out: dict[str, str] = {}

    def put(name, value):
        if value is None or name.split(".")[0] in _NOT_PARAMS or _is_path_value(value):
            return
        if isinstance(value, dict):
            for key, sub in flatten_params(value, name + ".", max_len).items():
                if sub != "None" and not _is_path_value(sub):
                    out[key] = sub
            return
        text = json.dumps(value) if isinstance(value, list) else str(value)
        out[name] = text if len(text) <= max_len else text[: max_len - 3] + "..."

    for item in overrides or ():
        item = str(item).lstrip("+~")
        key, _, value = item.partition("=")
        key = key.split("@")[0]
        node = _lookup(resolved, key)
        if isinstance(node, dict):  # a group choice: log the option name the user picked
            put(key, value)
        else:
            put(key, node if node is not None else (value or None))
    for section in ("model", "dataset", "simulator", "sampling"):
        put(section, resolved.get(section))
    for key in ("seed", "train_size", "objective"):
        put(key, resolved.get(key))
    if (resolved.get("transfer") or {}).get("enabled"):
        put("transfer", resolved["transfer"])
    if resolved.get("train_size") is None:
        out.setdefault("train_size", "all")
    return out


def git_tags(root=None) -> dict[str, str]:
    """``mlflow.source.git.commit`` and ``maltese.git_dirty`` (true/false) of the checkout; {} outside git."""
    import subprocess

    if root is None:
        from experiments.paths import repo_root

        root = repo_root()
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()
        status = subprocess.run(["git", "-C", str(root), "status", "--porcelain"], capture_output=True,
                                text=True, timeout=30, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return {}
    return {"mlflow.source.git.commit": commit, "maltese.git_dirty": "true" if status.strip() else "false"}


def _greater_is_better(metric: str) -> bool:
    return "/r/" in metric or metric.endswith("/r")


def best_child(client, parent_run_id: str, metric: str, greater_is_better: bool | None = None):
    """The FINISHED child run of ``parent_run_id`` with the best ``metric`` (lowest, or highest for r), or None."""
    parent = client.get_run(parent_run_id)
    higher = _greater_is_better(metric) if greater_is_better is None else greater_is_better
    found = client.search_runs([parent.info.experiment_id],
                               filter_string=f"tags.`mlflow.parentRunId` = '{parent_run_id}' and "
                                             "attributes.status = 'FINISHED'", max_results=5000)
    scored = [r for r in found if metric in r.data.metrics]
    if not scored:
        return None
    return (max if higher else min)(scored, key=lambda r: r.data.metrics[metric])


def summarize_sweep(client, parent_run_id: str, metric: str):
    """Copy the best child's metrics onto the sweep parent; tag and note the parent with a link to it."""
    from mlflow.entities import Metric

    best = best_child(client, parent_run_id, metric)
    if best is None:
        client.set_tag(parent_run_id, "maltese.best_run_id", "none (no finished job logged " + metric + ")")
        return None
    now = int(time.time() * 1000)
    metrics = [Metric(k, v, now, 0) for k, v in best.data.metrics.items()]
    for start in range(0, len(metrics), 900):  # log_batch takes at most 1000 metrics
        client.log_batch(parent_run_id, metrics=metrics[start:start + 900])
    experiment_id = best.info.experiment_id
    for key, value in {"maltese.best_run_id": best.info.run_id, "maltese.best_run_name": best.info.run_name,
                       "maltese.objective": metric, "maltese.best_objective": f"{best.data.metrics[metric]:.6g}",
                       "mlflow.note.content": f"Best job by `{metric}` = {best.data.metrics[metric]:.6g}: "
                                              f"[{best.info.run_name}](#/experiments/{experiment_id}/runs/"
                                              f"{best.info.run_id}) (run id `{best.info.run_id}`); its metrics "
                                              "are copied onto this parent run."}.items():
        client.set_tag(parent_run_id, key, value)
    return best


def register_best(run_id: str, tracking_uri: str | None = None, metric: str = "test_1a/mape/mean",
                  name: str = REGISTERED_MODEL_NAME, model_name: str = "model"):
    """Register a model as ``name`` (default ``maltese-surrogate``); returns the ``ModelVersion``.

    ``run_id`` may be a sweep parent (its best FINISHED child by ``metric`` is registered: lowest, highest
    for an r metric) or a job run (its own model). The version carries the source run's ``metric`` and the
    per-output test metrics as tags (``maltese.source_run_id``, ``metric.<name>``).
    """
    import mlflow
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=tracking_uri)
    run = client.get_run(run_id)
    if run.data.tags.get(SWEEP_TAG) == "true":
        best = best_child(client, run_id, metric)
        if best is None:
            raise LookupError(f"sweep parent {run_id} has no FINISHED child with metric {metric!r}")
        run = best
    saved = mlflow.get_tracking_uri()
    mlflow.set_tracking_uri(client.tracking_uri)
    try:
        found = mlflow.search_logged_models(experiment_ids=[run.info.experiment_id], output_format="list",
                                           filter_string=f"source_run_id = '{run.info.run_id}' and "
                                                         f"name = '{model_name}'")
        if not found:
            raise LookupError(f"run {run.info.run_id} logged no model named {model_name!r}")
        tags = {"maltese.source_run_id": run.info.run_id, "maltese.objective": metric}
        tags.update({f"metric.{k}": f"{v:.6g}" for k, v in run.data.metrics.items()
                     if k == metric or k.startswith(("test_1a/", "test_1b/")) and "/predict" not in k})
        return mlflow.register_model(found[-1].model_uri, name, tags=tags)
    finally:
        mlflow.set_tracking_uri(saved)


class MLflowSweepCallback(Callback):
    """Hydra callback: the sweep's experiment and parent run, created before the launcher starts any job."""

    def __init__(self):
        self._client = None
        self._run_id = None
        self._objective = None
        self._register = False
        self._uri = None
        self._sweep_dir = None

    def on_multirun_start(self, config, **kwargs) -> None:
        from experiments.paths import register_resolvers

        register_resolvers()
        tracking = config.tracking
        client = probe(tracking)
        experiment_id = get_or_create_experiment(client, tracking)
        sweep_dir = Path(config.hydra.sweep.dir)
        overrides = list(config.hydra.overrides.task)
        run = client.create_run(experiment_id, run_name=f"sweep-{time.strftime('%Y%m%d-%H%M%S')}",
                                tags={SWEEP_TAG: "true", "maltese.sweep_dir": str(sweep_dir),
                                      "maltese.overrides": " ".join(overrides)[:5000]})
        params = dict(config.hydra.sweeper.get("params") or {})
        for key, value in params.items():
            client.log_param(run.info.run_id, f"sweep.{key}", str(value)[:500])
        self._client, self._run_id = client, run.info.run_id
        self._objective = str(config.get("objective") or "test_1a/mape/mean")
        self._register = bool(tracking.get("register_model", False))
        self._uri = tracking_uri(tracking)
        for key, value in git_tags().items():
            client.set_tag(run.info.run_id, key, value)
        # a search (the Optuna sweeper): its budget and direction, so the parent run states what was spent
        for key in ("n_trials", "n_jobs", "direction", "study_name"):
            if config.hydra.sweeper.get(key) is not None:
                client.log_param(run.info.run_id, f"sweep.{key}", str(config.hydra.sweeper.get(key))[:500])
        if config.hydra.sweeper.get("n_trials") is not None:
            client.log_param(run.info.run_id, "sweep.objective", str(config.get("objective")))
        self._sweep_dir = sweep_dir
        os.environ[PARENT_ENV] = run.info.run_id
        sweep_dir.mkdir(parents=True, exist_ok=True)
        (sweep_dir / PARENT_FILE).write_text(json.dumps({"run_id": run.info.run_id, "experiment_id": experiment_id,
                                                         "tracking_uri": tracking_uri(tracking)}))
        # Hydra skips on_multirun_end when a job failed (the basic sweeper re-raises after the batch):
        # the parent run is then ended FAILED at exit instead of staying RUNNING.
        atexit.register(self._finish, "FAILED")

    def on_multirun_end(self, config, **kwargs) -> None:
        self._log_search_result()
        self._finish("FINISHED")

    def _log_search_result(self) -> None:
        """The Optuna sweeper's ``optimization_results.yaml``: artifact, ``best.<param>`` params, ``best_value``."""
        path = None if self._run_id is None else Path(self._sweep_dir) / "optimization_results.yaml"
        if path is None or not path.is_file():
            return
        import yaml

        with contextlib.suppress(Exception):
            result = yaml.safe_load(path.read_text())
            self._client.log_artifact(self._run_id, str(path))
            for key, value in (result.get("best_params") or {}).items():
                self._client.log_param(self._run_id, f"best.{key}", str(value)[:500])
            if result.get("best_value") is not None:
                self._client.log_metric(self._run_id, "best_value", float(result["best_value"]))

    def _finish(self, status: str) -> None:
        if self._run_id is None:
            return
        run_id, self._run_id = self._run_id, None
        try:
            best = summarize_sweep(self._client, run_id, self._objective)
            if best is not None:
                print(f"sweep parent {run_id}: best job {best.info.run_name} ({best.info.run_id}), "
                      f"{self._objective} = {best.data.metrics[self._objective]:.6g}", flush=True)
            if best is not None and self._register:
                version = register_best(run_id, self._uri, self._objective)
                print(f"registered {version.name} version {version.version} from run {best.info.run_id}", flush=True)
        except Exception as exc:  # a summary must never turn a finished sweep into a failure
            print(f"sweep parent {run_id}: no summary ({type(exc).__name__}: {exc})", flush=True)
        with contextlib.suppress(Exception):
            self._client.set_terminated(run_id, status=status)
        if os.environ.get(PARENT_ENV) == run_id:
            del os.environ[PARENT_ENV]


@contextlib.contextmanager
def finishing(active):
    """End the MLflow run ``active`` on leaving the block: FINISHED on success (a ``return`` inside counts),
    KILLED on Ctrl-C, FAILED otherwise, with the error as the ``error`` tag, ``error.txt`` and a line on stderr;
    the exception is re-raised."""
    import sys
    import traceback

    import mlflow

    status = "FAILED"
    try:
        yield active
        status = "FINISHED"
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

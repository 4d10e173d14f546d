"""The calibration surrogate: fit on a campaign (:mod:`experiments.calibration_campaign`), judged on held-out cases.

Split
    Whole cases (table pairs) go to train / validation / test, drawn by one child of the root seed
    (``SeedSequence(seed).spawn``): ``calibrate.surrogate.validation_fraction`` and ``test_fraction`` of the cases.
    The validation cases come last in the training rows, so the DNN's early stopping holds out exactly them.
Accuracy (:func:`surrogate_accuracy`)
    Per second on the test cases' rows: MAPE [%] and Pearson r per target (``test/mape/<target>``,
    ``test/r/<target>``). Cycle totals, what the optimiser uses: per test case, the surrogate's cycle fuel, NO and
    CO [g] against pMODES' (``test/total_error_pct/{fuel,no,co}`` mean absolute, ``.../max``), with the tables
    read at the load the surrogate predicts (``lookup_predicted``: what the optimiser does, the load following the
    predicted inlet pressure from the base run's), at the base run's load (``lookup_base``: ignoring the load
    shift a table causes) and at each run's own load (``lookup_actual``: the per-second model alone, summed;
    what is left there is the part of the response that is not a function of the current second: the wall and
    residual lags).
Cache
    The fitted model is pickled under ``<data_dir>/calibration/<campaign key>-<model key>.pkl`` (the model key:
    the surrogate config and seed), with its accuracy and fit time.
"""

from __future__ import annotations

import hashlib
import json
import pickle
import time
from pathlib import Path

import numpy as np

from experiments.calibration_campaign import EXTENSIVE_TARGETS, FEATURES, TARGETS

__all__ = ["split_cases", "fit_surrogate", "cycle_totals_model", "surrogate_accuracy", "load_or_fit_surrogate"]

TABLE_COLUMNS = (FEATURES.index("spark_offset_deg"), FEATURES.index("egr_table_fraction"))
TOTAL_COLUMNS = tuple(TARGETS.index(t) for t in EXTENSIVE_TARGETS)  # fuel, NO, CO


def split_cases(n_cases: int, validation_fraction: float, test_fraction: float, seed) -> dict:
    """Case indices per set: ``{"train", "validation", "test"}`` (each at least one case when n_cases >= 3)."""
    rng = np.random.default_rng(seed)
    order = rng.permutation(int(n_cases))
    n_test = max(1, int(round(test_fraction * n_cases)))
    n_val = max(1, int(round(validation_fraction * n_cases)))
    if n_cases - n_test - n_val < 1:
        raise ValueError(f"calibrate.campaign.n_cases = {n_cases} is not allowed: the validation and test cases "
                         f"({n_val} + {n_test}) leave none to train on")
    return {"test": np.sort(order[:n_test]), "validation": np.sort(order[n_test:n_test + n_val]),
            "train": np.sort(order[n_test + n_val:])}


def _rows(campaign, cases):
    mask = np.isin(campaign.case, cases)
    return campaign.features[mask], campaign.targets[mask]


def fit_surrogate(campaign, model, split):
    """Fit ``model`` (an unfitted sklearn-style estimator, e.g. ``DNNRegressor(target_transform="log")``) on
    the train cases' rows with the validation cases' rows last (early stopping holds out that share)."""
    x_train, y_train = _rows(campaign, split["train"])
    x_val, y_val = _rows(campaign, split["validation"])
    if hasattr(model, "validation_fraction") and getattr(model, "early_stopping_patience", None) is not None:
        model.set_params(validation_fraction=float(np.clip(len(x_val) / (len(x_train) + len(x_val)), 1e-3, 0.5)))
    return model.fit(np.vstack([x_train, x_val]), np.vstack([y_train, y_val]))


def cycle_totals_model(model, seconds: dict, rpm_breakpoints, load_breakpoints, bias=None, load_iterations=2):
    """The surrogate's differentiable cycle totals [fuel, NO, CO g] of the fuelled ``seconds`` (rpm,
    torque_demand_nm, wall_temperature_k, load_fraction where the tables are read first, p_min_pa and
    p_span_pa of the load axis, time_s: :func:`experiments.calibration_campaign.base_series`); the load follows
    the predicted inlet pressure ``load_iterations`` times and the wall temperature follows the load
    (:func:`experiments.calibration_campaign.wall_response_k`); 0: the tables are read at ``load_fraction``
    and the wall stays the base run's."""
    from surrogate.calibration import CycleTotals

    from experiments.calibration_campaign import wall_response_k

    n = len(seconds["rpm"])
    fixed = np.column_stack([seconds["rpm"], seconds["torque_demand_nm"], seconds["wall_temperature_k"],
                             np.zeros(n), np.zeros(n)])
    return CycleTotals(model, fixed, seconds["rpm"], seconds["load_fraction"], rpm_breakpoints, load_breakpoints,
                       TABLE_COLUMNS, TOTAL_COLUMNS, bias=bias,
                       inlet_pressure_column=TARGETS.index("inlet_pressure_pa"),
                       load_range_pa=(seconds["p_min_pa"], seconds["p_span_pa"]), load_iterations=load_iterations,
                       wall_column=FEATURES.index("wall_temperature_k") if load_iterations else None,
                       wall_response_k=wall_response_k(seconds["time_s"]) if load_iterations else None)


def _mape_r(y_true, y_pred):
    mape = 100.0 * np.mean(np.abs(y_pred - y_true) / np.abs(y_true), axis=0)
    r = np.array([np.corrcoef(y_true[:, k], y_pred[:, k])[0, 1] for k in range(y_true.shape[1])])
    return mape, r


def surrogate_accuracy(model, campaign, split) -> dict:
    """MLflow metrics of the held-out accuracy (module docstring)."""
    metrics = {}
    for name in ("validation", "test"):
        x, y = _rows(campaign, split[name])
        mape, r = _mape_r(y, model.predict(x))
        for k, target in enumerate(TARGETS):
            metrics[f"{name}/mape/{target}"] = float(mape[k])
            metrics[f"{name}/r/{target}"] = float(r[k])
    test = split["test"]
    looked_up = {}
    for label, iterations in (("base", 0), ("predicted", 2)):
        totals = cycle_totals_model(model, campaign.base, campaign.rpm_breakpoints, campaign.load_breakpoints,
                                    load_iterations=iterations)
        looked_up[label] = np.array([totals.value(campaign.tables[c].reshape(-1)) for c in test])
    own_lookup = np.array([np.asarray(model.predict(_rows(campaign, [c])[0]))[:, list(TOTAL_COLUMNS)].sum(axis=0)
                           for c in test])
    row_sums = np.array([_rows(campaign, [c])[1][:, list(TOTAL_COLUMNS)].sum(axis=0) for c in test])
    simulated = campaign.totals_g[test]
    for label, predicted in (("base", looked_up["base"]), ("predicted", looked_up["predicted"]),
                             ("actual", own_lookup)):
        error = 100.0 * (predicted / simulated - 1.0)
        for k, total in enumerate(("fuel", "no", "co")):
            metrics[f"test/total_error_pct/{total}/lookup_{label}"] = float(np.mean(np.abs(error[:, k])))
            metrics[f"test/total_error_pct/{total}/lookup_{label}/max"] = float(np.max(np.abs(error[:, k])))
            metrics[f"test/total_bias_pct/{total}/lookup_{label}"] = float(np.mean(error[:, k]))
    # the rows of a case sum to its simulated totals (fuel cut-off seconds add nothing): a check of the data
    metrics["test/row_sum_vs_total_max_pct"] = float(np.max(np.abs(100.0 * (row_sums / simulated - 1.0))))
    return metrics


def model_key(surrogate_cfg: dict, seed) -> str:
    text = json.dumps({"surrogate": surrogate_cfg, "seed": seed}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def load_or_fit_surrogate(data_dir, campaign, make_model, surrogate_cfg: dict, split, seed):
    """``(model, metrics, fit_s, reused)``: the cached fitted surrogate of (campaign, config, seed), or a fit."""
    path = Path(data_dir) / "calibration" / f"{campaign.key}-{model_key(surrogate_cfg, seed)}.pkl"
    if campaign.key and path.exists():
        with path.open("rb") as fh:
            stored = pickle.load(fh)
        return stored["model"], stored["metrics"], stored["fit_s"], True
    start = time.perf_counter()
    model = fit_surrogate(campaign, make_model(), split)
    fit_s = time.perf_counter() - start
    metrics = surrogate_accuracy(model, campaign, split)
    if campaign.key:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        with tmp.open("wb") as fh:
            pickle.dump({"model": model, "metrics": metrics, "fit_s": fit_s}, fh)
        tmp.replace(path)
    return model, metrics, fit_s, False

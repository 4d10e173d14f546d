"""Accuracy metrics of the paper (§3.1): Pearson r and MAPE, plus MAE and RMSE as extras.

All functions take ``y_true`` and ``y_pred`` in original units. For 1-D inputs they return a float; for
2-D inputs of shape (n_samples, n_outputs) they return one value per output (column).

* Pearson product-moment correlation ``r = cov(y, yhat) / (std(y) std(yhat))``; NaN when either side is
  constant (r is undefined there).
* MAPE ``= mean(100 * |y - yhat| / |y|)`` in percent, as in the paper. It needs non-zero targets; a zero
  target raises ``ValueError`` rather than silently producing inf.
* MAE ``= mean(|y - yhat|)`` and RMSE ``= sqrt(mean((y - yhat)^2))``, in the units of the output.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from surrogate.validation import check_2d_finite

__all__ = ["pearson_r", "mape", "mae", "rmse", "METRICS", "per_output_metrics", "flatten_metrics"]


def _pair(y_true, y_pred):
    t = check_2d_finite(y_true, "y_true", allow_1d=True)
    p = check_2d_finite(y_pred, "y_pred", allow_1d=True)
    if t.shape != p.shape:
        raise ValueError(f"y_true has shape {t.shape} but y_pred has shape {p.shape}; they must match")
    return t, p


def _out(values: np.ndarray, one_d: bool):
    return float(values[0]) if one_d else values


def pearson_r(y_true, y_pred):
    """Pearson correlation coefficient per output (dimensionless, in [-1, 1])."""
    t, p = _pair(y_true, y_pred)
    one_d = t.ndim == 1
    t2, p2 = t.reshape(len(t), -1), p.reshape(len(p), -1)
    dt, dp = t2 - t2.mean(axis=0), p2 - p2.mean(axis=0)
    num = (dt * dp).sum(axis=0)
    den = np.sqrt((dt * dt).sum(axis=0) * (dp * dp).sum(axis=0))
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)
    return _out(np.clip(r, -1.0, 1.0), one_d)


def mape(y_true, y_pred):
    """Mean absolute percentage error per output [%]. Raises ValueError if any target is zero."""
    t, p = _pair(y_true, y_pred)
    one_d = t.ndim == 1
    t2, p2 = t.reshape(len(t), -1), p.reshape(len(p), -1)
    zero = t2 == 0
    if zero.any():
        cols = sorted(set(np.nonzero(zero)[1].tolist()))
        raise ValueError(f"MAPE is undefined for zero targets: y_true has {int(zero.sum())} zero(s) in output column(s) {cols}")
    return _out(100.0 * np.mean(np.abs(t2 - p2) / np.abs(t2), axis=0), one_d)


def mae(y_true, y_pred):
    """Mean absolute error per output, in the output's units."""
    t, p = _pair(y_true, y_pred)
    return _out(np.mean(np.abs(t - p).reshape(len(t), -1), axis=0), t.ndim == 1)


def rmse(y_true, y_pred):
    """Root-mean-square error per output, in the output's units."""
    t, p = _pair(y_true, y_pred)
    return _out(np.sqrt(np.mean(((t - p) ** 2).reshape(len(t), -1), axis=0)), t.ndim == 1)


METRICS = {"r": pearson_r, "mape": mape, "mae": mae, "rmse": rmse}


def per_output_metrics(y_true, y_pred, output_names: Sequence[str], metrics: Sequence[str] = tuple(METRICS)):
    """Table of metrics per output: ``{output_name: {metric_name: value}}``.

    ``y_true`` and ``y_pred`` have shape (n_samples, len(output_names)); ``metrics`` are keys of ``METRICS``.
    """
    t, p = _pair(y_true, y_pred)
    t2 = t.reshape(len(t), -1)
    names = list(output_names)
    if len(names) != t2.shape[1]:
        raise ValueError(f"{len(names)} output_names given for {t2.shape[1]} output column(s)")
    if len(set(names)) != len(names):
        raise ValueError(f"output_names must be unique; got {names}")
    unknown = [m for m in metrics if m not in METRICS]
    if unknown:
        raise ValueError(f"unknown metric(s) {unknown}; known: {list(METRICS)}")
    values = {m: np.atleast_1d(METRICS[m](t2, p.reshape(len(p), -1))) for m in metrics}
    return {name: {m: float(values[m][j]) for m in metrics} for j, name in enumerate(names)}


def flatten_metrics(table, prefix: str = "") -> dict[str, float]:
    """``{"prefix/metric/output": value}`` from a ``per_output_metrics`` table (e.g. ``test_1a/mape/no_ppm``)."""
    head = f"{prefix}/" if prefix else ""
    return {f"{head}{m}/{name}": v for name, row in table.items() for m, v in row.items()}

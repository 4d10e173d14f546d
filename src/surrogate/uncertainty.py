"""``ConformalIntervals``: prediction intervals calibrated on validation cases (beyond the paper).

Split conformal prediction (Vovk, Gammerman & Shafer, "Algorithmic Learning in a Random World", 2005;
Lei et al., "Distribution-free predictive inference for regression", JASA 2018), normalised by the
ensemble's spread (Papadopoulos et al. 2002, "normalised nonconformity"). Per output j and point i:

    score_ij = |y_ij - m_ij| / (s_ij + f_j |m_ij|)

with m the prediction, s the members' standard deviation (``DNNEnsemble.predict(X, return_std=True)``;
0 for a single model) and f_j a floor in relative units: the median over the calibration points of
s_ij / |m_ij| (1 when the spread is 0 everywhere, which makes the score a relative error). The floor keeps a
point where the members happen to agree from getting a zero-width interval. The half-width at level 1 - a is

    h_ij = q_j (s_ij + f_j |m_ij|),   q_j = the ceil((n + 1)(1 - a)) / n empirical quantile of score_.j

over the n calibration points. The calibration points are the validation *cases* split off the training
cases (``surrogate.validation.split_by_case``): whole drive cycles the model never trained on, so the scores
measure what a new parameter combination costs, not the interpolation between neighbouring seconds. Every
case weighs the same (``case_id``): a quantile over points would let long cases dominate.

The guarantee is marginal and holds for data exchangeable with the calibration cases (test-data-1b and 1c
are; 1a shares the training commutes; test-data-2 is outside the training range, where the intervals are
expected to under-cover: that is what the range flag, ``surrogate.domain``, is for).
"""

from __future__ import annotations

import numpy as np

from surrogate.validation import check_2d_finite

__all__ = ["ConformalIntervals", "coverage"]


def _weighted_quantile(values: np.ndarray, weights: np.ndarray, level: float) -> float:
    """The smallest value whose weighted CDF reaches ``level`` (the 'higher' empirical quantile)."""
    order = np.argsort(values, kind="stable")
    cdf = np.cumsum(weights[order])
    cdf /= cdf[-1]
    idx = int(np.searchsorted(cdf, level, side="left"))
    return float(values[order][min(idx, len(values) - 1)])


class ConformalIntervals:
    """Per-output, spread-normalised split-conformal intervals (see the module docstring).

    Parameters
    ----------
    level : float
        Nominal coverage 1 - a, in (0, 1) (default 0.9: 90 % intervals).

    Fitted attributes
    -----------------
    quantile_ : ndarray (n_outputs,)
        q_j, the calibrated multiplier of each output's scale.
    floor_ : ndarray (n_outputs,)
        f_j, the relative floor of the scale [-].
    n_calibration_points_, n_calibration_cases_ : int
    """

    def __init__(self, level: float = 0.9):
        self.level = level

    def _check_level(self) -> float:
        level = self.level
        if isinstance(level, bool) or not isinstance(level, (int, float, np.floating)) or not 0.0 < level < 1.0:
            raise ValueError(f"level must be a coverage in (0, 1); got {level!r}")
        return float(level)

    def fit(self, y_true, y_mean, y_std=None, case_id=None):
        """Calibrate on validation points: observed ``y_true``, predicted ``y_mean`` (and spread ``y_std``)."""
        level = self._check_level()
        y = check_2d_finite(y_true, "y_true")
        m = check_2d_finite(y_mean, "y_mean")
        s = np.zeros_like(m) if y_std is None else check_2d_finite(y_std, "y_std")
        if not (y.shape == m.shape == s.shape):
            raise ValueError(f"y_true, y_mean and y_std must have one shape; got {y.shape}, {m.shape}, {s.shape}")
        if np.any(s < 0):
            raise ValueError("y_std must be non-negative")
        scale_rel = s / np.maximum(np.abs(m), np.finfo(float).tiny)
        floor = np.median(scale_rel, axis=0)
        self.floor_ = np.where(floor > 0, floor, 1.0)
        score = np.abs(y - m) / self._scale(m, s)
        groups = np.zeros(len(y), dtype=np.int64) if case_id is None else np.asarray(case_id)
        if len(groups) != len(y):
            raise ValueError(f"case_id has {len(groups)} entries but y_true has {len(y)} rows")
        _, inverse, counts = np.unique(groups, return_inverse=True, return_counts=True)
        weights = 1.0 / counts[inverse]  # every case weighs the same
        n_cases = len(counts)
        # finite-sample correction of split conformal, counted in cases (the independent units)
        target = min(np.ceil((n_cases + 1) * level) / n_cases, 1.0)
        self.quantile_ = np.array([_weighted_quantile(score[:, j], weights, target) for j in range(y.shape[1])])
        self.n_calibration_points_, self.n_calibration_cases_ = len(y), n_cases
        return self

    def _scale(self, m, s):
        return s + self.floor_ * np.abs(m)

    def half_width(self, y_mean, y_std=None) -> np.ndarray:
        """h = q (s + f |m|) per point and output [the outputs' units]."""
        if not hasattr(self, "quantile_"):
            raise RuntimeError("ConformalIntervals is not fitted; call fit(y_true, y_mean, y_std) first")
        m = check_2d_finite(y_mean, "y_mean")
        s = np.zeros_like(m) if y_std is None else check_2d_finite(y_std, "y_std")
        if m.shape[1] != len(self.quantile_):
            raise ValueError(f"y_mean has {m.shape[1]} outputs but the intervals were fitted on {len(self.quantile_)}")
        return self.quantile_ * self._scale(m, s)

    def interval(self, y_mean, y_std=None) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` bounds at ``level``."""
        h = self.half_width(y_mean, y_std)
        m = np.asarray(y_mean, dtype=np.float64)
        return m - h, m + h


def coverage(y_true, lower, upper) -> np.ndarray:
    """Share of points with ``lower <= y_true <= upper``, per output (column) [-]."""
    y = np.asarray(y_true, dtype=np.float64)
    return np.mean((y >= lower) & (y <= upper), axis=0)

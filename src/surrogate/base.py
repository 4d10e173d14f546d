"""``ScaledRegressor``: the sklearn-style base class of every surrogate model.

It owns what all models share: input checks, the paper's MinMax+Standard scaling of inputs and outputs
(fitted in ``fit``), and the inverse transform of predictions, so that ``predict`` always returns
original units.

``target_transform`` (a constructor parameter of every model; default ``"none"``, the paper's protocol):
``"log"`` scales ln(y) instead of y, so that a squared-error loss weighs relative errors (what MAPE
measures) and NO and CO, which span three decades, are not fitted on their largest values only. It is a
departure from the paper, for MAPE-minded users; targets must then be strictly positive. Subclasses implement ``_fit_scaled(Xs, ys)`` and ``_predict_scaled(Xs)`` on scaled
float64 arrays of shape (n, n_features) and (n, n_outputs).
"""

from __future__ import annotations

import abc

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted

from surrogate.scaling import MinMaxStandardScaler
from surrogate.validation import check_X, check_X_y

__all__ = ["ScaledRegressor", "TARGET_TRANSFORMS"]

TARGET_TRANSFORMS = ("none", "log")


class ScaledRegressor(RegressorMixin, BaseEstimator, metaclass=abc.ABCMeta):
    """Base class: scale inputs and outputs in ``fit``, inverse-transform in ``predict``.

    Fitted attributes
    -----------------
    x_scaler_, y_scaler_ : MinMaxStandardScaler
    n_features_in_, n_outputs_ : int
    y_ndim_ : int, 1 if ``y`` was 1-D (then ``predict`` returns 1-D), else 2.
    """

    target_transform = "none"  # overridden by the subclasses' constructor parameter

    def _target_forward(self, y: np.ndarray) -> np.ndarray:
        """y in original units -> the space the scaler and the model see (``target_transform``)."""
        transform = self.target_transform
        if transform not in TARGET_TRANSFORMS:
            raise ValueError(f"target_transform = {transform!r} is not allowed: expected one of {TARGET_TRANSFORMS}")
        if transform == "log":
            if not np.all(y > 0.0):
                bad = tuple(int(i) for i in np.argwhere(~(y > 0.0))[0])
                raise ValueError(f"target_transform = 'log' needs strictly positive targets; y{list(bad)} = "
                                 f"{float(y[bad])!r}")
            return np.log(y)
        return y

    def _target_inverse(self, y: np.ndarray) -> np.ndarray:
        return np.exp(y) if self.target_transform == "log" else y

    def fit(self, X, y):
        X, y2, was_1d = check_X_y(X, y)
        y2 = self._target_forward(y2)
        self.x_scaler_ = MinMaxStandardScaler().fit(X)
        self.y_scaler_ = MinMaxStandardScaler().fit(y2)
        self.n_features_in_ = X.shape[1]
        self.n_outputs_ = y2.shape[1]
        self.y_ndim_ = 1 if was_1d else 2
        self._fit_scaled(self.x_scaler_._forward(X), self.y_scaler_._forward(y2))
        return self

    def predict(self, X):
        if "x_scaler_" not in self.__dict__:  # sklearn's check_is_fitted costs ~10 us of a ~35 us single call
            check_is_fitted(self, "x_scaler_")
        X = check_X(X, self.n_features_in_)
        ys = np.asarray(self._predict_scaled(self.x_scaler_._forward(X)), dtype=np.float64)
        y = self._target_inverse(self.y_scaler_._inverse(ys.reshape(len(X), self.n_outputs_)))
        return y[:, 0] if self.y_ndim_ == 1 else y

    @abc.abstractmethod
    def _fit_scaled(self, Xs: np.ndarray, ys: np.ndarray) -> None:
        """Train on scaled inputs and outputs (each subclass's model)."""

    @abc.abstractmethod
    def _predict_scaled(self, Xs: np.ndarray) -> np.ndarray:
        """Predict scaled outputs for scaled inputs."""

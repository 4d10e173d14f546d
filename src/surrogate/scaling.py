"""Preprocessing of the paper: ``MinMaxScaler`` then ``StandardScaler`` on inputs and on outputs.

The paper (§3.1, "Setup") applies scikit-learn's ``MinMaxScaler`` (to [0, 1]) and then ``StandardScaler``
(zero mean, unit variance) to every input and output, and after inference applies the inverse of
``StandardScaler`` and then of ``MinMaxScaler`` so that metrics are computed on the original scale.

``MinMaxStandardScaler`` fits exactly those two scikit-learn transformers (kept in ``minmax_`` and
``standard_``). Both are affine per column, so their composition is one affine map ``z = x * scale_ +
offset_``; ``transform`` and ``inverse_transform`` apply that map with plain numpy, which keeps the
single-configuration prediction latency of the DNN in the microseconds. The result equals the two-step
scikit-learn pipeline to rounding (checked in the tests).
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.preprocessing import MinMaxScaler, StandardScaler
from sklearn.utils.validation import check_is_fitted

from surrogate.validation import check_X

__all__ = ["MinMaxStandardScaler"]


class MinMaxStandardScaler(TransformerMixin, BaseEstimator):
    """MinMaxScaler (feature range [0, 1]) followed by StandardScaler, as one affine transform per column.

    Attributes
    ----------
    minmax_, standard_ : the fitted scikit-learn transformers, in the order the paper applies them.
    scale_, offset_ : ndarray of shape (n_features,), the composed map ``z = x * scale_ + offset_``.
    n_features_in_ : int
    """

    def fit(self, X, y=None):
        X = check_X(X)
        self.minmax_ = MinMaxScaler().fit(X)
        self.standard_ = StandardScaler().fit(self.minmax_.transform(X))
        # standard_.scale_ is 1 for a constant column, minmax_ likewise, so the map stays finite.
        self.scale_ = self.minmax_.scale_ / self.standard_.scale_
        self.offset_ = (self.minmax_.min_ - self.standard_.mean_) / self.standard_.scale_
        self.n_features_in_ = X.shape[1]
        return self

    def transform(self, X):
        check_is_fitted(self, "scale_")
        return self._forward(check_X(X, self.n_features_in_))

    def inverse_transform(self, Z):
        check_is_fitted(self, "scale_")
        return self._inverse(check_X(Z, self.n_features_in_, name="Z"))

    # Unchecked versions for callers that have validated already (the prediction hot path).
    def _forward(self, X: np.ndarray) -> np.ndarray:
        return X * self.scale_ + self.offset_

    def _inverse(self, Z: np.ndarray) -> np.ndarray:
        return (Z - self.offset_) / self.scale_

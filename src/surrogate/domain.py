"""``InputDomain``: a boundary model of the training inputs, the range flag of every prediction (beyond the paper).

Calibration tools flag a prediction whose inputs lie outside what the model was trained on (MATLAB MBC's
boundary models, ETAS ASCMO's validity range). Here the distance of a point to the training inputs is the
mean Euclidean distance to its ``n_neighbors`` nearest training points in standardised input space (each
column to zero mean, unit variance over the training rows), found with scikit-learn's ``NearestNeighbors``
(a KD-tree over at most ``max_points`` training rows, a seeded random subset when there are more). The
threshold is the ``quantile`` of the same distance over the validation *cases* (whole drive cycles split off
the training cases, never trained on): a point farther from the training data than all but
1 - ``quantile`` of a new in-range case's points is flagged. So by construction about 1 - ``quantile`` of
the points of a case drawn like the training cases are flagged, whatever the units of the inputs.

Why a nearest-neighbour distance and not a convex hull: the campaign's inputs fill a curved, thin region of
the 10-D space (air mass, inlet pressure and fuel flow are nearly collinear along the load), whose convex
hull holds large empty parts; distances follow the data.
"""

from __future__ import annotations

import numpy as np

from surrogate.validation import check_X

__all__ = ["InputDomain"]


class InputDomain:
    """k-nearest-neighbour distance to the training inputs, with a threshold set on validation cases.

    Parameters
    ----------
    n_neighbors : int
        Neighbours averaged (default 5).
    quantile : float
        Validation-case quantile of the distance used as the threshold, in (0, 1] (default 0.99).
    max_points : int
        Training rows kept in the tree (a seeded random subset beyond that; default 20,000).
    random_state : int or None
        Seed of that subset.

    Fitted attributes
    -----------------
    mean_, std_ : ndarray (n_features,)
        The standardisation of the training inputs.
    threshold_ : float
        The distance at ``quantile`` of the validation points [standardised units].
    n_features_in_ : int
    """

    def __init__(self, n_neighbors: int = 5, quantile: float = 0.99, max_points: int = 20_000, random_state=None):
        self.n_neighbors = n_neighbors
        self.quantile = quantile
        self.max_points = max_points
        self.random_state = random_state

    def fit(self, X_train, X_validation):
        """Index the training inputs; set ``threshold_`` from the validation inputs (cases never trained on)."""
        from sklearn.neighbors import NearestNeighbors

        if not 0.0 < float(self.quantile) <= 1.0:
            raise ValueError(f"quantile must be in (0, 1]; got {self.quantile!r}")
        k = int(self.n_neighbors)
        X = check_X(X_train, name="X_train")
        V = check_X(X_validation, X.shape[1], name="X_validation")
        if len(X) <= k:
            raise ValueError(f"X_train has {len(X)} rows; more than n_neighbors = {k} are needed")
        self.n_features_in_ = X.shape[1]
        self.mean_ = X.mean(axis=0)
        std = X.std(axis=0)
        self.std_ = np.where(std > 0, std, 1.0)  # a constant column (one level swept) adds nothing
        if len(X) > int(self.max_points):
            rows = np.random.default_rng(self.random_state).choice(len(X), int(self.max_points), replace=False)
            X = X[np.sort(rows)]
        self._tree = NearestNeighbors(n_neighbors=k).fit(self._standardise(X))
        self.threshold_ = float(np.quantile(self._raw_distance(V), float(self.quantile)))
        return self

    def _standardise(self, X):
        return (X - self.mean_) / self.std_

    def _raw_distance(self, X):
        dist, _ = self._tree.kneighbors(self._standardise(X))
        return dist.mean(axis=1)

    def distance(self, X) -> np.ndarray:
        """Distance to the training inputs over the threshold, per point [-]: > 1 is outside the range."""
        if not hasattr(self, "threshold_"):
            raise RuntimeError("InputDomain is not fitted; call fit(X_train, X_validation) first")
        X = check_X(X, self.n_features_in_)
        return self._raw_distance(X) / max(self.threshold_, np.finfo(float).tiny)

    def in_range(self, X) -> np.ndarray:
        """True where a point is no farther from the training inputs than the threshold."""
        return self.distance(X) <= 1.0

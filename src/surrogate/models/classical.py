"""The classical regressors of the paper (§3.1) with library-default hyperparameters.

Each class wraps one base estimator in ``sklearn.multioutput.MultiOutputRegressor`` (one model per output,
as in the paper) behind ``ScaledRegressor`` (MinMax+Standard scaling of inputs and outputs; predictions in
original units). All share one constructor, so a Hydra ``_target_`` can point at any of them::

    RandomForest(params=None, random_state=None, n_jobs=None)

* ``params``: dict of hyperparameters passed to the base estimator; ``None`` means library defaults
  (the paper's setting). ``random_state`` and ``n_jobs`` are not accepted inside ``params``.
* ``random_state``: passed to the base estimator when it takes one (trees, boosting, bagging, Ridge);
  the linear model, k-NN and SVR are deterministic and ignore it.
* ``n_jobs``: for base estimators that parallelise themselves (``n_jobs`` argument: forests, bagging,
  k-NN, linear model, XGBoost, LightGBM) it goes to the base estimator; for the others (SVR, trees,
  AdaBoost, gradient boosting, Ridge) it goes to ``MultiOutputRegressor``, which then fits the outputs
  in parallel processes (prediction stays in-process). ``None`` keeps each library's default.

Paper short names: lm rg knn svm dt rfr etr abr br gbr xgb, plus lgbm (LightGBM) beyond the paper.
"""

from __future__ import annotations

import numpy as np
from sklearn import ensemble, linear_model, neighbors, svm, tree
from sklearn.multioutput import MultiOutputRegressor
from sklearn.utils.validation import check_is_fitted

from surrogate.base import ScaledRegressor

__all__ = [
    "ClassicalRegressor", "Linear", "Ridge", "KNeighbors", "SupportVector", "DecisionTree", "RandomForest",
    "ExtraTrees", "AdaBoost", "Bagging", "GradientBoosting", "XGBoost", "LightGBM",
]


def _xgb_regressor(**kw):
    from xgboost import XGBRegressor  # imported on use: xgboost is heavy to import

    return XGBRegressor(**kw)


def _lgbm_regressor(**kw):
    from lightgbm import LGBMRegressor

    return LGBMRegressor(**kw)


class ClassicalRegressor(ScaledRegressor):
    """Base of the classical models; subclasses set the class attributes below.

    Fitted attributes: ``estimator_`` (the fitted ``MultiOutputRegressor``) plus those of ``ScaledRegressor``.
    """

    short_name: str = ""
    _factory = None  # callable(**kwargs) -> unfitted base estimator
    _takes_random_state: bool = False
    _takes_n_jobs: bool = False
    _quiet: dict = {}  # verbosity settings only (not hyperparameters), overridable through params

    def __init__(self, params=None, random_state=None, n_jobs=None, target_transform="none"):
        self.params = params
        self.random_state = random_state
        self.n_jobs = n_jobs
        self.target_transform = target_transform

    def make_base_estimator(self):
        """The unfitted per-output estimator: library defaults updated by ``params``."""
        params = dict(self.params or {})
        clash = sorted({"random_state", "n_jobs"} & params.keys())
        if clash:
            raise ValueError(f"pass {clash} as constructor argument(s) of {type(self).__name__}, not inside params")
        kw = {**self._quiet, **params}
        if self._takes_random_state and self.random_state is not None:
            kw["random_state"] = self.random_state
        if self._takes_n_jobs and self.n_jobs is not None:
            kw["n_jobs"] = self.n_jobs
        return type(self)._factory(**kw)

    def _fit_scaled(self, Xs, ys):
        outer_jobs = None if self._takes_n_jobs else self.n_jobs
        self.estimator_ = MultiOutputRegressor(self.make_base_estimator(), n_jobs=outer_jobs).fit(Xs, ys)

    def _predict_scaled(self, Xs):
        check_is_fitted(self, "estimator_")
        # In-process, one output after another (what MultiOutputRegressor.predict does with n_jobs=None):
        # with an outer n_jobs, joblib would ship each fitted model to a worker on every call, which costs
        # more than the prediction itself.
        return np.column_stack([est.predict(Xs) for est in self.estimator_.estimators_])


def _model(name, short, factory, random_state, n_jobs, doc, quiet=None):
    cls = type(name, (ClassicalRegressor,), {
        "__doc__": f"``{short}``: {doc}, one per output, library defaults (see module docstring).",
        "__module__": __name__,
        "short_name": short,
        "_factory": staticmethod(factory),
        "_takes_random_state": random_state,
        "_takes_n_jobs": n_jobs,
        "_quiet": quiet or {},
    })
    return cls


Linear = _model("Linear", "lm", linear_model.LinearRegression, False, True, "ordinary least squares (LinearRegression)")
Ridge = _model("Ridge", "rg", linear_model.Ridge, True, False, "ridge regression (Ridge)")
KNeighbors = _model("KNeighbors", "knn", neighbors.KNeighborsRegressor, False, True, "k-nearest-neighbour regression")
SupportVector = _model("SupportVector", "svm", svm.SVR, False, False, "support vector regression (SVR, RBF kernel)")
DecisionTree = _model("DecisionTree", "dt", tree.DecisionTreeRegressor, True, False, "decision tree (CART)")
RandomForest = _model("RandomForest", "rfr", ensemble.RandomForestRegressor, True, True, "random forest")
ExtraTrees = _model("ExtraTrees", "etr", ensemble.ExtraTreesRegressor, True, True, "extremely randomised trees")
AdaBoost = _model("AdaBoost", "abr", ensemble.AdaBoostRegressor, True, False, "AdaBoost.R2 over decision trees")
Bagging = _model("Bagging", "br", ensemble.BaggingRegressor, True, True, "bagging of decision trees")
GradientBoosting = _model("GradientBoosting", "gbr", ensemble.GradientBoostingRegressor, True, False, "gradient boosting")
XGBoost = _model("XGBoost", "xgb", _xgb_regressor, True, True, "XGBoost gradient-boosted trees (XGBRegressor)")
# LightGBM logs a line per fit at its default verbosity; verbose=-1 silences it without changing the model.
LightGBM = _model("LightGBM", "lgbm", _lgbm_regressor, True, True, "LightGBM gradient boosting (LGBMRegressor)",
                  quiet={"verbose": -1})

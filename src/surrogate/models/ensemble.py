"""``DNNEnsemble``: a deep ensemble of independently seeded ``DNNRegressor`` members (beyond the paper).

Lakshminarayanan, Pritzel & Blundell, "Simple and scalable predictive uncertainty estimation using deep
ensembles", NeurIPS 2017: K networks of one architecture, each from its own random initialisation and its
own shuffles, trained on the same data. The prediction is the members' mean (in original units);
``predict(X, return_std=True)`` also gives the members' standard deviation per output and point, the
spread used as an uncertainty signal.

Seeds: ``random_state`` seeds a ``numpy.random.SeedSequence`` whose ``n_members`` children seed the members
(member k's seed does not depend on ``n_members``). Members are trained one after another (``n_jobs=1``) or
in ``n_jobs`` worker processes (joblib's loky backend; each member then trains on ``num_threads`` torch
threads, default 1 so the workers do not oversubscribe the cores). The result is the same either way.

Every constructor argument other than ``n_members`` and ``n_jobs`` is a ``DNNRegressor`` argument, given to
each member (``random_state`` excepted, see above).
"""

from __future__ import annotations

import inspect

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted

from surrogate.models.dnn import DNNRegressor, _seed_sequence
from surrogate.models.stacked import StackedNetworks
from surrogate.validation import check_X, check_X_y

__all__ = ["DNNEnsemble"]

_MEMBER_PARAMS = tuple(p for p in inspect.signature(DNNRegressor.__init__).parameters
                       if p not in ("self", "random_state"))


def _fit_member(params: dict, seed: int, X, y):
    return DNNRegressor(**params, random_state=seed).fit(X, y)


class DNNEnsemble(RegressorMixin, BaseEstimator):
    """K independently seeded ``DNNRegressor`` networks; mean prediction, members' spread on request.

    Parameters
    ----------
    n_members : int
        Number of networks K.
    n_jobs : int or None
        Worker processes training members in parallel; None or 1 = one after another in this process.
    hidden_layers, units, epochs, batch_size, learning_rate, backend, batches_per_step, num_threads,
    accelerator, verbose, target_transform, activation, weight_decay, lr_schedule, early_stopping_patience,
    validation_fraction
        Passed to every member (see ``DNNRegressor``). ``num_threads=None`` with ``n_jobs > 1`` trains each
        member on one torch thread.
    random_state : int, RandomState or None
        Root seed of the members' seeds.

    Fitted attributes
    -----------------
    members_ : list of DNNRegressor
    member_seeds_ : list of int
    n_features_in_, n_outputs_ : int
    """

    def __init__(self, n_members=5, n_jobs=None, hidden_layers=6, units=16, epochs=50, batch_size=16,
                 learning_rate=1e-3, backend="manual", batches_per_step=256, num_threads=None, accelerator="cpu",
                 random_state=None, verbose=False, target_transform="none", activation="relu", weight_decay=0.0,
                 lr_schedule="constant", early_stopping_patience=None, validation_fraction=0.1, progress="none"):
        self.progress = progress  # each member's (DNNRegressor.progress)
        self.n_members = n_members
        self.n_jobs = n_jobs
        self.hidden_layers = hidden_layers
        self.units = units
        self.epochs = epochs
        self.batch_size = batch_size
        self.learning_rate = learning_rate
        self.backend = backend
        self.batches_per_step = batches_per_step
        self.num_threads = num_threads
        self.accelerator = accelerator
        self.random_state = random_state
        self.verbose = verbose
        self.target_transform = target_transform
        self.activation = activation
        self.weight_decay = weight_decay
        self.lr_schedule = lr_schedule
        self.early_stopping_patience = early_stopping_patience
        self.validation_fraction = validation_fraction

    def _member_params(self, parallel: bool) -> dict:
        params = {name: getattr(self, name) for name in _MEMBER_PARAMS}
        if parallel and params["num_threads"] is None:
            params["num_threads"] = 1
        return params

    def fit(self, X, y):
        n = self.n_members
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n_members must be a positive integer; got {n!r}")
        X, y2, was_1d = check_X_y(X, y)
        y_fit = y2[:, 0] if was_1d else y2
        seeds = [int(c.generate_state(1)[0] >> 1) for c in _seed_sequence(self.random_state).spawn(int(n))]
        jobs = 1 if self.n_jobs is None else int(self.n_jobs)
        parallel = jobs != 1 and n > 1
        params = self._member_params(parallel)
        if parallel:
            from joblib import Parallel, delayed

            members = Parallel(n_jobs=jobs, backend="loky")(delayed(_fit_member)(params, s, X, y_fit) for s in seeds)
        else:
            members = [_fit_member(params, s, X, y_fit) for s in seeds]
        self.members_ = list(members)
        self.__dict__.pop("_stacked_cache", None)
        self.member_seeds_ = seeds
        self.n_features_in_ = X.shape[1]
        self.n_outputs_ = y2.shape[1]
        self.y_ndim_ = 1 if was_1d else 2
        return self

    def fit_transfer(self, X, y, random_state=None, **kwargs):
        """Adapt every member with ``DNNRegressor.fit_transfer(X, y, **kwargs)``, one after another.

        Member k's shuffles are seeded by child k of ``SeedSequence(random_state)`` (default: each member's
        own). The members stay independent, so the adapted ensemble's spread still measures their
        disagreement. Returns ``self``.
        """
        check_is_fitted(self, "members_")
        seeds = ([None] * len(self.members_) if random_state is None else
                 [int(c.generate_state(1)[0] >> 1) for c in _seed_sequence(random_state).spawn(len(self.members_))])
        for member, seed in zip(self.members_, seeds):
            member.fit_transfer(X, y, random_state=seed, **kwargs)
        self.__dict__.pop("_stacked_cache", None)
        return self

    def predict(self, X, return_std: bool = False):
        """Mean of the members' predictions [original units]; with ``return_std``, ``(mean, std)``.

        ``std`` is the members' population standard deviation (ddof 0) per point and output, same shape as
        the mean; it is 0 for a one-member ensemble.
        """
        check_is_fitted(self, "members_")
        X = check_X(X, self.n_features_in_)
        stack = self._member_predictions(X)  # float32: the networks' precision
        mean = stack.mean(axis=0).astype(np.float64)
        if not return_std:
            return mean
        return mean, stack.std(axis=0).astype(np.float64)

    def _member_predictions(self, X: np.ndarray) -> np.ndarray:
        """Every member's prediction [original units], shape (K, n, n_outputs) (1-D targets: (K, n)).

        The networks run as one stack (``surrogate.models.stacked``), with the members' scalers and target
        transform: each slice is that member's ``predict`` (float32 arithmetic; see that module).
        """
        members = self.members_
        # the stack copies the weights: rebuilt when a member's network or any of its parameters changed
        # (torch bumps a tensor's _version on every in-place change: optimiser steps, load_state_dict)
        key = [(id(m.network_), tuple(p._version for p in m.network_.parameters())) for m in members]
        stacked = self.__dict__.get("_stacked_cache")
        if stacked is None or stacked[0] != key:
            stacked = (key, StackedNetworks(members))
            self.__dict__["_stacked_cache"] = stacked
        stack = stacked[1](X)
        return stack[..., 0] if self.y_ndim_ == 1 else stack

    def __getstate__(self):
        state = super().__getstate__()
        state.pop("_stacked_cache", None)  # rebuilt on the first predict after unpickling
        return state

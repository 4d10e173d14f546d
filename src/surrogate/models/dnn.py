"""``DNNRegressor``: the paper's DNN as an sklearn-style estimator, trained by Lightning.

Architecture (``surrogate.models.network.MLP``): n_inputs -> ``hidden_layers`` x Dense(``units``, ReLU)
named HL0.. -> linear output layer; paper values 10 -> 6 x 16 -> 5. Training: Adam (lr 1e-3), mean squared
error on the MinMax+Standard-scaled outputs, ``epochs`` epochs of shuffled mini-batches of ``batch_size``
(paper protocol: epochs=50, batch_size=16). ``predict`` returns original units.

Reproducibility: ``random_state`` seeds a ``numpy.random.SeedSequence`` that is split into one seed for the
weight initialisation and one for the per-epoch shuffles (a third child seeds ``fit_transfer``'s
shuffles). Only local ``torch.Generator`` objects are used; no global RNG is read or changed. On CPU the
same seed gives bit-identical weights.

Beyond the paper (for the hyper-parameter search; the defaults are the paper's protocol, bit for bit):
``activation`` (relu | tanh | silu | gelu; the hand-written ``manual`` backend implements ReLU only, so
other activations train with autograd), ``weight_decay`` (AdamW when > 0), ``lr_schedule`` (constant |
cosine to 1 % over ``epochs``) and early stopping (``early_stopping_patience``: the last
``validation_fraction`` of the training rows is held out, which is whole cases when the rows come ordered by
case as the campaign's do; training stops when their MSE has not improved for that many epochs and the best
epoch's weights are kept; ``epochs`` is then the maximum).

Transfer learning (``fit_transfer``): continue from the fitted network with the named layers frozen
(``requires_grad=False``, default HL0-HL2) and the others (default HL3-HL5 and the output layer) trained
on new data with a fresh Adam state. The scalers fitted on the original training data are kept, not
refitted: the frozen layers were learned on inputs in that scaling, and out-of-range data (e.g. 20 % more
fuel) must reach them as out-of-range values, not be squeezed back into [0, 1].
"""

from __future__ import annotations

import contextlib
import logging
import numbers
import sys
import warnings

import numpy as np
import torch
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from surrogate.base import ScaledRegressor
from surrogate.models.network import MLP, inference_forward, init_glorot_uniform_
from surrogate.validation import check_X_y

__all__ = ["DNNRegressor"]

_BACKENDS = ("manual", "autograd")
_PROGRESS = ("none", "epoch", "bar")


def _seed_sequence(random_state) -> np.random.SeedSequence:
    if random_state is None:
        return np.random.SeedSequence()
    if isinstance(random_state, (int, np.integer)):
        return np.random.SeedSequence(int(random_state))
    return np.random.SeedSequence(int(check_random_state(random_state).randint(2**31 - 1)))


def _torch_generator(seq: np.random.SeedSequence) -> torch.Generator:
    g = torch.Generator()
    g.manual_seed(int(seq.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1)))
    return g


@contextlib.contextmanager
def _torch_threads(n):
    if n is None:
        yield
        return
    old = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(old)


class _NoTips(logging.Filter):
    """Drops Lightning's advertising tips ('💡 Tip: ... litlogger / litmodels')."""

    def filter(self, record):
        return "Tip:" not in str(record.getMessage())[:20]


@contextlib.contextmanager
def _quiet_lightning(verbose: bool):
    """Silence Lightning's start-up banners (GPU/TPU availability, 'max_epochs reached') unless verbose.

    Verbose: Lightning's INFO lines once each and without its tips. Lightning adds its own console handler
    when the root logger has none at import time; once Hydra (or anyone) configures the root logger, every
    line would print twice, so such a logger stops propagating while it trains.
    """
    if verbose:
        root_handled = logging.getLogger().hasHandlers()
        saved = []
        tips = _NoTips()
        # a logger's filter sees only the records logged on it: the tips come from the rank_zero loggers
        for name in ("lightning.pytorch", "lightning.fabric", "lightning.pytorch.utilities.rank_zero",
                     "lightning.fabric.utilities.rank_zero"):
            lg = logging.getLogger(name)
            saved.append((lg, lg.propagate))
            if lg.handlers and root_handled:
                lg.propagate = False
            lg.addFilter(tips)
        try:
            yield
        finally:
            for lg, propagate in saved:
                lg.propagate = propagate
                lg.removeFilter(tips)
        return
    loggers = [logging.getLogger(n) for n in ("lightning.pytorch", "lightning.fabric", "lightning")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.WARNING)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", module=r"lightning(\.|$)")
            yield
    finally:
        for lg, lv in zip(loggers, levels):
            lg.setLevel(lv)


class DNNRegressor(ScaledRegressor):
    """Paper DNN: 10 -> six Dense(16, ReLU) HL0..HL5 -> 5, Adam + MSE, epochs=50, batch_size=16.

    Parameters
    ----------
    hidden_layers, units : int
        Number of hidden Dense layers (named HL0..) and units in each; paper 6 and 16.
    epochs, batch_size : int
        Training protocol; paper 50 and 16 (one Adam update per batch).
    learning_rate : float
        Adam step size (Keras' default 1e-3).
    backend : {"manual", "autograd"}
        How gradients are computed: hand-written flat-buffer backpropagation (fast on CPU) or autograd.
        Same maths; see ``surrogate.models.lightning_module``.
    batches_per_step : int
        Adam updates per Lightning training step (framework overhead is paid once per step).
    num_threads : int or None
        ``torch.set_num_threads`` during training (restored afterwards); None leaves it unchanged.
    accelerator : str
        Lightning accelerator ("cpu", "gpu", "auto"). Bit-identical reproducibility is promised on CPU.
    random_state : int, RandomState or None
    verbose : bool
        Show Lightning's progress bar and messages (each once, without its tips).
    progress : {"none", "epoch", "bar"}
        What a fit prints when not ``verbose``: nothing, one line per epoch on stderr (loss, validation
        loss, seconds), or Lightning's progress bar.
    target_transform : {"none", "log"}
        See ``surrogate.base``.
    activation : {"relu", "tanh", "silu", "gelu"}
        Hidden-layer activation (paper: relu).
    weight_decay : float
        Decoupled weight decay (AdamW) [1/step, scaled by the learning rate]; 0 = Adam (paper).
    lr_schedule : {"constant", "cosine"}
        Learning rate over the epochs (paper: constant).
    early_stopping_patience : int or None
        Epochs without improvement of the held-out MSE before training stops; None = train every epoch.
    validation_fraction : float
        Share of the training rows (the last ones) held out for early stopping, in (0, 0.5].

    Fitted attributes
    -----------------
    network_ : MLP (on CPU after training)
    seed_ : int, the root entropy actually used (log it to reproduce a ``random_state=None`` run)
    loss_curve_, epoch_wall_s_ : list of float, per-epoch training MSE (scaled units) and wall time [s]
    val_loss_curve_ : list of float, per-epoch MSE (scaled units) on ``fit``'s ``eval_set`` (empty without one)
    stop_loss_curve_, best_epoch_ : early stopping's held-out MSE per epoch and the epoch kept (else [] / None)
    frozen_layers_, transfer_loss_curve_, transfer_epoch_wall_s_ : set by ``fit_transfer``
    plus ``x_scaler_``, ``y_scaler_``, ``n_features_in_``, ``n_outputs_`` from ``ScaledRegressor``.
    """

    def __init__(self, hidden_layers=6, units=16, epochs=50, batch_size=16, learning_rate=1e-3,
                 backend="manual", batches_per_step=256, num_threads=None, accelerator="cpu",
                 random_state=None, verbose=False, target_transform="none", progress="none", activation="relu",
                 weight_decay=0.0, lr_schedule="constant", early_stopping_patience=None, validation_fraction=0.1):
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
        self.target_transform = target_transform
        self.verbose = verbose
        self.progress = progress
        self.activation = activation
        self.weight_decay = weight_decay
        self.lr_schedule = lr_schedule
        self.early_stopping_patience = early_stopping_patience
        self.validation_fraction = validation_fraction

    # -- parameter checks -------------------------------------------------------------------------
    @staticmethod
    def _positive_int(name, value):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be a positive integer; got {value!r}")
        return int(value)

    def _check_params(self):
        for name in ("hidden_layers", "units", "epochs", "batch_size", "batches_per_step"):
            self._positive_int(name, getattr(self, name))
        lr = self.learning_rate
        if isinstance(lr, bool) or not isinstance(lr, numbers.Real) or not (lr > 0 and np.isfinite(lr)):
            raise ValueError(f"learning_rate must be a positive number; got {self.learning_rate!r}")
        if self.backend not in _BACKENDS:
            raise ValueError(f"backend must be one of {_BACKENDS}; got {self.backend!r}")
        if self.progress not in _PROGRESS:
            raise ValueError(f"progress must be one of {_PROGRESS}; got {self.progress!r}")
        from surrogate.models.lightning_module import LR_SCHEDULES
        from surrogate.models.network import ACTIVATIONS

        if self.activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}; got {self.activation!r}")
        if self.lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"lr_schedule must be one of {LR_SCHEDULES}; got {self.lr_schedule!r}")
        wd = self.weight_decay
        if isinstance(wd, bool) or not isinstance(wd, numbers.Real) or not (wd >= 0 and np.isfinite(wd)):
            raise ValueError(f"weight_decay must be a non-negative number; got {wd!r}")
        if self.early_stopping_patience is not None:
            self._positive_int("early_stopping_patience", self.early_stopping_patience)
            if not 0 < float(self.validation_fraction) <= 0.5:
                raise ValueError(f"validation_fraction must be in (0, 0.5]; got {self.validation_fraction!r}")

    # -- training ---------------------------------------------------------------------------------
    def fit(self, X, y, eval_set=None):
        """Fit on (X, y); ``eval_set=(X_val, y_val)`` is only watched: its loss per epoch is ``val_loss_curve_``.

        The watched set never changes the weights (no early stopping, no selection), so a fit with or
        without it gives the same network.
        """
        self._eval_set = eval_set
        try:
            return super().fit(X, y)
        finally:
            self.__dict__.pop("_eval_set", None)

    def _scaled_eval(self):
        eval_set = self.__dict__.get("_eval_set")
        return None if eval_set is None else self._scaled_tensors(*eval_set)

    def _scaled_tensors(self, X, y):
        """Checked (X, y) in original units -> float32 tensors in the fitted scaling (watched or stopping rows)."""
        Xv, yv, _ = check_X_y(X, y, n_features=self.n_features_in_, n_outputs=self.n_outputs_)
        xs = self.x_scaler_._forward(Xv)
        ys = self.y_scaler_._forward(self._target_forward(yv))
        return (torch.from_numpy(np.ascontiguousarray(xs, dtype=np.float32)),
                torch.from_numpy(np.ascontiguousarray(ys, dtype=np.float32)))

    def _fit_scaled(self, Xs, ys):
        self._check_params()
        seq = _seed_sequence(self.random_state)
        self.seed_ = int(seq.entropy) if isinstance(seq.entropy, int) else seq.entropy
        init_seq, shuffle_seq, _ = seq.spawn(3)
        with torch.random.fork_rng(devices=[]):  # nn.Linear's own init draws from the global RNG
            net = MLP(Xs.shape[1], ys.shape[1], int(self.hidden_layers), int(self.units), str(self.activation))
        init_glorot_uniform_(net, _torch_generator(init_seq))
        validation = None
        if self.early_stopping_patience is not None:
            n_val = max(1, int(round(float(self.validation_fraction) * len(Xs))))
            if len(Xs) - n_val < 1:
                raise ValueError(f"early stopping holds out {n_val} of {len(Xs)} rows: nothing left to train on")
            validation = tuple(torch.from_numpy(np.ascontiguousarray(a[-n_val:], dtype=np.float32)) for a in (Xs, ys))
            Xs, ys = Xs[:-n_val], ys[:-n_val]
        module = self._train(net, Xs, ys, int(self.epochs), int(self.batch_size), float(self.learning_rate),
                             _torch_generator(shuffle_seq), validation=validation, early=True,
                             val_data=self._scaled_eval(), patience=self.early_stopping_patience)
        self.network_ = net
        self.loss_curve_, self.epoch_wall_s_ = list(module.epoch_loss), list(module.epoch_wall_s)
        self.val_loss_curve_ = list(module.val_loss)
        self.stop_loss_curve_, self.best_epoch_ = list(module.stop_loss), module.best_epoch

    def _epoch_line(self, what):
        def line(epoch, n_epochs, loss, val, wall_s):
            text = f"{what} epoch {epoch}/{n_epochs}: loss {loss:.4g}"
            if val is not None:
                text += f", eval_loss {val:.4g}"  # the watched eval_set (the pipeline: test_1a)
            print(f"{text} ({wall_s:.1f} s)", file=sys.stderr, flush=True)
        return line

    def _train(self, net, Xs, ys, epochs, batch_size, lr, generator, validation=None, early=False, val_data=None,
               what="DNN", patience=None, anchor_strength=0.0):
        import lightning as L  # imported on use: predicting with a fitted model needs no Lightning

        from surrogate.models.batches import ShuffledChunks
        from surrogate.models.lightning_module import MLPModule

        X = torch.from_numpy(np.ascontiguousarray(Xs, dtype=np.float32))
        y = torch.from_numpy(np.ascontiguousarray(ys, dtype=np.float32))
        data = ShuffledChunks(X, y, batch_size, int(self.batches_per_step), generator)
        lines = self.progress == "epoch" and not self.verbose
        bar = bool(self.verbose) or self.progress == "bar"
        # the manual backend's backpropagation is written for ReLU; other activations go through autograd
        backend = self.backend if str(self.activation) == "relu" and not anchor_strength else "autograd"
        module = MLPModule(net, lr, batch_size, backend, weight_decay=float(self.weight_decay),
                           lr_schedule=str(self.lr_schedule) if early else "constant", epochs=epochs,
                           validation=validation, patience=patience,
                           val_data=val_data, on_epoch_end=self._epoch_line(what) if lines else None,
                           anchor_strength=anchor_strength)
        with _torch_threads(self.num_threads), _quiet_lightning(self.verbose):
            trainer = L.Trainer(
                max_epochs=epochs, accelerator=self.accelerator, devices=1, logger=False,
                enable_checkpointing=False, enable_progress_bar=bar,
                enable_model_summary=False, num_sanity_val_steps=0, barebones=not bar,
            )
            trainer.fit(module, train_dataloaders=data)
        net.cpu()
        self.__dict__.pop("_inference_cache", None)  # parameter storage was rebound during training
        return module

    def _predict_scaled(self, Xs):
        x = torch.from_numpy(np.ascontiguousarray(Xs, dtype=np.float32))
        weights_t, biases = self._inference_params()
        with torch.inference_mode():
            return inference_forward(x, weights_t, biases, getattr(self, "activation", "relu")).numpy()

    def _inference_params(self):
        """Detached, transposed views of ``network_``'s parameters, for ``inference_forward``.

        The views share storage with the parameters, so in-place changes (``load_state_dict``, optimiser
        steps) are seen. They are rebuilt after every training call and when ``network_`` is replaced;
        code that swaps a parameter's storage by hand (``p.data = ...``) must delete ``_inference_cache``.
        """
        net = self.network_
        cache = self.__dict__.get("_inference_cache")
        if cache is None or cache[0] is not net:
            layers = net.layers()
            weights_t = [layer.linear.weight.detach().t() for layer in layers]
            biases = [layer.linear.bias.detach() for layer in layers]
            cache = (net, (weights_t, biases))
            self.__dict__["_inference_cache"] = cache
        return cache[1]

    def __getstate__(self):
        state = super().__getstate__()
        state.pop("_inference_cache", None)  # views are rebuilt on first predict after unpickling
        return state

    # -- transfer learning ------------------------------------------------------------------------
    def fit_transfer(self, X, y, freeze=("HL0", "HL1", "HL2"), epochs=None, batch_size=None,
                     learning_rate=None, random_state=None, anchor_strength=0.0, validation=None,
                     early_stopping_patience=None):
        """Continue training the fitted network on (X, y) with the layers in ``freeze`` frozen.

        Frozen layers get ``requires_grad=False`` and are left bit-identical; all other layers (by default
        HL3-HL5 and the output layer) are trained with a fresh Adam state. The original ``x_scaler_`` and
        ``y_scaler_`` are kept (see the module docstring). ``epochs``, ``batch_size`` and
        ``learning_rate`` default to the estimator's; ``random_state`` seeds the shuffles (default: derived
        from ``seed_``). Returns ``self``.
        """
        check_is_fitted(self, "network_")
        self._check_params()
        X, y2, _ = check_X_y(X, y, n_features=self.n_features_in_, n_outputs=self.n_outputs_)
        if isinstance(freeze, str):
            freeze = (freeze,)
        names = self.network_.layer_names
        unknown = [f for f in freeze if f not in names]
        if unknown:
            raise ValueError(f"freeze names unknown layer(s) {unknown}; the layers are {list(names)}")
        if set(freeze) >= set(names):
            raise ValueError("freeze lists every layer; nothing would be trained")
        epochs = self._positive_int("epochs", self.epochs if epochs is None else epochs)
        batch_size = self._positive_int("batch_size", self.batch_size if batch_size is None else batch_size)
        lr = float(self.learning_rate if learning_rate is None else learning_rate)
        if not lr > 0:
            raise ValueError(f"learning_rate must be positive; got {lr}")
        if random_state is None:
            seq = np.random.SeedSequence(self.seed_).spawn(3)[2]
        else:
            seq = _seed_sequence(random_state)
        if early_stopping_patience is not None:
            self._positive_int("early_stopping_patience", early_stopping_patience)
            if validation is None:
                raise ValueError("early_stopping_patience needs validation=(X_val, y_val) rows to stop on")
        stop = None if validation is None else self._scaled_tensors(*validation)
        strength = float(anchor_strength)
        if not (strength >= 0 and np.isfinite(strength)):
            raise ValueError(f"anchor_strength must be a non-negative number; got {anchor_strength!r}")
        for name, layer in zip(names, self.network_.layers()):
            layer.requires_grad_(name not in freeze)
        module = self._train(self.network_, self.x_scaler_._forward(X),
                             self.y_scaler_._forward(self._target_forward(y2)),
                             epochs, batch_size, lr, _torch_generator(seq), what="DNN transfer",
                             validation=stop, patience=early_stopping_patience, anchor_strength=strength)
        self.transfer_best_epoch_ = module.best_epoch
        self.transfer_stop_loss_curve_ = list(module.stop_loss)
        self.frozen_layers_ = tuple(n for n in names if n in freeze)
        self.transfer_loss_curve_ = list(module.epoch_loss)
        self.transfer_epoch_wall_s_ = list(module.epoch_wall_s)
        return self

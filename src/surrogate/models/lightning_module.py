"""The LightningModule that trains the MLP: MSE loss, Adam, manual optimisation, many updates per step.

Each Lightning ``training_step`` receives a chunk of rows from ``ShuffledChunks`` and performs one Adam
update per ``batch_size`` slice of it (``automatic_optimization = False``), so Lightning's per-step
bookkeeping is paid once per chunk rather than once per update; the updates themselves are exactly the
batch-``batch_size`` updates of the paper's protocol.

Two backends compute the gradients:

* ``"manual"`` (default): ``FlatMLP`` - hand-written backpropagation into one flat buffer, see
  ``surrogate.models.backprop`` (about 3x faster per update on CPU);
* ``"autograd"``: ``F.mse_loss`` + ``manual_backward`` - the plain reference, for any device or precision.

Both use ``torch.optim.Adam`` (fused kernel where the device supports it, else foreach) over the
parameters that have ``requires_grad=True``.
"""

from __future__ import annotations

import copy
import math
import time

import lightning as L
import torch
from torch.nn import functional as F

from surrogate.models.backprop import FlatMLP
from surrogate.models.network import MLP

__all__ = ["MLPModule", "make_adam", "LR_SCHEDULES"]

#: Learning-rate schedules over the epochs (beyond the paper's constant rate).
LR_SCHEDULES = ("constant", "cosine")
_COSINE_FLOOR = 0.01  # the cosine schedule ends at 1 % of the initial rate


def make_adam(params, lr: float, weight_decay: float = 0.0) -> torch.optim.Optimizer:
    """Adam with PyTorch defaults (betas 0.9/0.999, eps 1e-8, as Keras 2.0.8) and the fused kernel if available.

    ``weight_decay > 0``: AdamW (decoupled weight decay) with the same defaults; 0 gives plain Adam.
    """
    params = list(params)
    cls, kw = (torch.optim.AdamW, {"weight_decay": float(weight_decay)}) if weight_decay else (torch.optim.Adam, {})
    try:
        return cls(params, lr=lr, fused=True, **kw)
    except RuntimeError:  # fused kernel not supported for this device/dtype
        return cls(params, lr=lr, foreach=True, **kw)


class MLPModule(L.LightningModule):
    """Train ``net``; optionally with weight decay, a learning-rate schedule and early stopping.

    ``validation=(X, y)`` with ``patience``: after every epoch the MSE on ``validation`` is computed; training
    stops when it has not improved for ``patience`` epochs and the best epoch's weights are put back
    (``best_epoch``, ``stop_loss``). ``epochs`` sizes the cosine schedule. ``val_data=(X, y)`` is only
    watched: its MSE per epoch is ``val_loss`` (it never changes the weights); ``on_epoch_end(epoch, n_epochs,
    loss, val_loss or None, wall_s)`` is called after every epoch (the progress line).
    """

    def __init__(self, net: MLP, learning_rate: float, batch_size: int, backend: str = "manual",
                 weight_decay: float = 0.0, lr_schedule: str = "constant", epochs: int | None = None,
                 validation=None, patience: int | None = None, val_data=None, on_epoch_end=None,
                 anchor_strength: float = 0.0):
        super().__init__()
        if backend not in ("manual", "autograd"):
            raise ValueError(f"backend must be 'manual' or 'autograd'; got {backend!r}")
        if anchor_strength and backend != "autograd":
            raise ValueError("anchor_strength > 0 (L2-SP) needs backend='autograd'")
        if lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"lr_schedule must be one of {LR_SCHEDULES}; got {lr_schedule!r}")
        self.net = net
        self.learning_rate = learning_rate
        self.batch_size = batch_size
        self.backend = backend
        self.weight_decay = weight_decay
        self.lr_schedule = lr_schedule
        self.epochs = epochs
        self.validation = validation
        self.patience = patience
        self.stop_loss: list[float] = []  # early stopping's validation MSE per epoch
        self.best_epoch: int | None = None
        # (X, y) scaled tensors watched after each epoch (never trained on): MSE in the same units as epoch_loss
        self.val_data = val_data
        self.val_loss: list[float] = []
        self.on_epoch_end = on_epoch_end
        # L2-SP (Li, Grandvalet & Davoine, ICML 2018): a penalty anchor_strength * sum (w - w0)^2 over the trained
        # parameters, w0 their values when training starts (the pretrained network), added to the MSE
        self.anchor_strength = float(anchor_strength)
        self._anchor = ([(p, p.detach().clone()) for p in net.parameters() if p.requires_grad]
                        if self.anchor_strength else [])
        self._best_state = None
        self.automatic_optimization = False
        self.flat: FlatMLP | None = None
        self.epoch_loss: list[float] = []  # mean squared error on the scaled outputs, per epoch
        self.epoch_wall_s: list[float] = []

    def forward(self, x):
        return self.net(x)

    def configure_optimizers(self):
        if self.backend == "manual":
            self.flat = FlatMLP(self.net)
            params = self.flat.segments
        else:
            params = [p for p in self.net.parameters() if p.requires_grad]
            if not params:
                raise ValueError("every layer is frozen; nothing to train")
        return make_adam(params, self.learning_rate, self.weight_decay)

    def on_train_epoch_start(self):
        self._sse = torch.zeros((), device=self.device)
        self._n_values = 0
        self._t0 = time.perf_counter()

    def training_step(self, batch, batch_idx):
        xc, yc = batch
        opt = self.optimizers(use_pl_optimizer=False)
        bs = self.batch_size
        sse = self._sse
        if self.backend == "manual":
            backward = self.flat.backward
            for s in range(0, len(xc), bs):
                sse.add_(backward(xc[s:s + bs], yc[s:s + bs]))
                opt.step()
        else:
            for s in range(0, len(xc), bs):
                xb, yb = xc[s:s + bs], yc[s:s + bs]
                opt.zero_grad(set_to_none=True)
                loss = F.mse_loss(self.net(xb), yb)
                total = loss + self._anchor_penalty() if self._anchor else loss
                self.manual_backward(total)
                opt.step()
                sse.add_(loss.detach() * yb.numel())
        self._n_values += yc.numel()
        return None

    def _anchor_penalty(self):
        return self.anchor_strength * sum(((p - p0.to(p.device)) ** 2).sum() for p, p0 in self._anchor)

    def on_train_epoch_end(self):
        self.epoch_loss.append(float(self._sse) / max(self._n_values, 1))
        epoch = len(self.epoch_loss)
        if self.lr_schedule == "cosine" and self.epochs:
            frac = min(epoch / self.epochs, 1.0)
            lr = self.learning_rate * (_COSINE_FLOOR + (1 - _COSINE_FLOOR) * 0.5 * (1 + math.cos(math.pi * frac)))
            for group in self.optimizers(use_pl_optimizer=False).param_groups:
                group["lr"] = lr
        if self.validation is not None and self.patience:
            xv, yv = self.validation
            with torch.no_grad():
                loss = float(F.mse_loss(self.net(xv), yv))
            self.stop_loss.append(loss)
            if self.best_epoch is None or loss < min(self.stop_loss[:-1]):
                self.best_epoch = epoch
                self._best_state = copy.deepcopy({k: v.detach().clone() for k, v in self.net.state_dict().items()})
            elif epoch - self.best_epoch >= self.patience:
                self.trainer.should_stop = True
        self.epoch_wall_s.append(time.perf_counter() - self._t0)
        val = None
        if self.val_data is not None:
            xv, yv = self.val_data
            with torch.no_grad():
                val = float(F.mse_loss(self.net(xv.to(self.device)), yv.to(self.device)))
            self.val_loss.append(val)
        if self.on_epoch_end is not None:
            self.on_epoch_end(len(self.epoch_loss), self.trainer.max_epochs, self.epoch_loss[-1], val,
                              self.epoch_wall_s[-1])

    def on_train_end(self):
        if self.flat is not None:
            self.flat.release()
            self.flat = None
        if self._best_state is not None:  # early stopping: back to the best validation epoch
            self.net.load_state_dict(self._best_state)
            self._best_state = None

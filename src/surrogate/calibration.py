"""Differentiable cycle totals of a per-second surrogate, for a table optimiser (issue 17, item 4).

A calibration table enters a cycle only through the values the ECU reads at each second's operating point, and
that lookup is linear in the table: local value = W @ cells, W the bilinear weights of every second
(``pmodes.drive.calibration_tables.bilinear_weights``). A fitted DNN (``DNNRegressor`` or ``DNNEnsemble``,
``target_transform`` "none" or "log") is rewritten as a float64 torch function of the inputs in original units
(:func:`torch_predictor`: the input scaler, the network, the inverse output scaler, exp), so the cycle totals

    total_k(cells) = sum over seconds of y_k(x_t(cells)) [g per 1-s second for a flow in g/s]

and their gradients with respect to every table cell come from one autograd pass per total
(:class:`CycleTotals`). No hydra, no mlflow.
"""

from __future__ import annotations

import copy

import numpy as np
import torch

__all__ = ["torch_predictor", "CycleTotals"]


def _member_predictor(model):
    net = copy.deepcopy(model.network_).double()
    for p in net.parameters():
        p.requires_grad_(False)
    xs, xo = (torch.as_tensor(a, dtype=torch.float64) for a in (model.x_scaler_.scale_, model.x_scaler_.offset_))
    ys, yo = (torch.as_tensor(a, dtype=torch.float64) for a in (model.y_scaler_.scale_, model.y_scaler_.offset_))
    log = model.target_transform == "log"

    def predict(x):
        y = (net(x * xs + xo) - yo) / ys
        return torch.exp(y) if log else y
    return predict


def torch_predictor(model):
    """``f(x) -> y``: the fitted ``model``'s prediction as a float64 torch function (original units in and out;
    an ensemble's mean), differentiable in ``x``."""
    members = getattr(model, "members_", None)
    if members is None:
        return _member_predictor(model)
    parts = [_member_predictor(m) for m in members]
    return lambda x: torch.stack([p(x) for p in parts]).mean(dim=0)


class CycleTotals:
    """Cycle totals of ``model``'s outputs ``total_columns`` as functions of the table cells.

    Parameters
    ----------
    model : fitted DNNRegressor or DNNEnsemble
    fixed_features : array (n_seconds, n_features)
        Every second's inputs; the columns ``table_columns`` are overwritten by the tables' values there.
    weights : array (n_seconds, n_cells)
        Bilinear lookup weights of the seconds (the same for every table).
    table_columns : sequence of int
        The input column of each table (e.g. spark offset, EGR).
    total_columns : sequence of int
        The outputs summed over the seconds.
    bias : array or None
        Multiplies the totals (a cycle-total bias correction, 1 = none).
    """

    def __init__(self, model, fixed_features, weights, table_columns, total_columns, bias=None):
        self._f = torch_predictor(model)
        self._x = torch.as_tensor(np.asarray(fixed_features, dtype=float))
        self._w = torch.as_tensor(np.asarray(weights, dtype=float))
        self._tables = [int(c) for c in table_columns]
        self._totals = [int(c) for c in total_columns]
        self.bias = np.ones(len(self._totals)) if bias is None else np.asarray(bias, dtype=float)
        self.n_cells = int(self._w.shape[1])
        self.evaluations = 0

    def _forward(self, cells):
        local = self._w @ cells.reshape(len(self._tables), self.n_cells).T
        x = self._x.clone()
        for k, column in enumerate(self._tables):
            x[:, column] = local[:, k]
        y = self._f(x)
        return y[:, self._totals].sum(dim=0) * torch.as_tensor(self.bias)

    def value(self, cells) -> np.ndarray:
        """The totals at the flattened tables ``cells`` (n_tables * n_cells,)."""
        self.evaluations += 1
        with torch.no_grad():
            return self._forward(torch.as_tensor(np.asarray(cells, dtype=float))).numpy()

    def value_and_jacobian(self, cells):
        """``(totals, jacobian)``: the totals and d total / d cell, shape (n_totals, n_tables * n_cells)."""
        self.evaluations += 1
        c = torch.as_tensor(np.asarray(cells, dtype=float)).clone().requires_grad_(True)
        totals = self._forward(c)
        rows = [torch.autograd.grad(totals[k], c, retain_graph=k < len(self._totals) - 1)[0]
                for k in range(len(self._totals))]
        return totals.detach().numpy(), torch.stack(rows).numpy()

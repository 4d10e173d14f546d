"""Differentiable cycle totals of a per-second surrogate, for a table optimiser (issue 17, item 4).

A calibration table enters a cycle only through the values the ECU reads at each second's operating point, and
that lookup is bilinear in the second's speed and load and linear in the cells (the lookup of
``pmodes.drive.calibration_tables.bilinear_clamped``, rewritten in torch). A fitted DNN (``DNNRegressor`` or
``DNNEnsemble``, ``target_transform`` "none" or "log") is rewritten as a float64 torch function of the inputs in original units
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


def _interval(breakpoints, values):
    """Clamped interval index and fraction of ``values`` on ``breakpoints`` (torch; the fraction keeps its
    gradient, the index is piecewise constant)."""
    b = breakpoints
    q = torch.clamp(values, float(b[0]), float(b[-1]))
    k = torch.clamp(torch.searchsorted(b, q.detach(), right=True) - 1, 0, b.numel() - 2)
    return k, (q - b[k]) / (b[k + 1] - b[k])


class CycleTotals:
    """Cycle totals of ``model``'s outputs ``total_columns`` as functions of the table cells.

    The ECU reads every table at the second's engine speed and load; under torque control the load itself
    moves with the tables (a retarded spark needs more air for the same torque). With ``inlet_pressure_column``
    the model's predicted inlet pressure p [Pa] gives the load u = clip((p - p_min) / p_span, 0, 1) (the ECU's
    load axis at that second's speed, ``pmodes.drive.maps.EcuMaps.load_for_inlet_pressure``), and the tables are
    re-read there ``load_iterations`` times (a fixed point, differentiated through); without it the tables are
    read at the given ``load_fraction``. The load also heats the cylinder wall, a lagged state: with
    ``wall_column`` and ``wall_response_k`` (a matrix, d wall_t / d load_k [K], causal), the wall temperature
    input becomes base + ``wall_response_k`` @ (load - base load) at every load update.

    Parameters
    ----------
    model : fitted DNNRegressor or DNNEnsemble
    fixed_features : array (n_seconds, n_features)
        Every second's inputs; the columns ``table_columns`` are overwritten by the tables' values there.
    rpm, load_fraction : arrays (n_seconds,)
        Where the seconds read the tables first [rpm], [-] (e.g. the base calibration's run).
    rpm_breakpoints, load_breakpoints : sequences
        The tables' axes; cells are row-major (rpm, load), one table after the other.
    table_columns : sequence of int
        The input column of each table (e.g. spark offset, EGR).
    total_columns : sequence of int
        The outputs summed over the seconds.
    bias : array or None
        Multiplies the totals (a cycle-total bias correction, 1 = none).
    inlet_pressure_column : int or None
    load_range_pa : (p_min, p_span) arrays (n_seconds,) or None
    load_iterations : int
    wall_column : int or None
    wall_response_k : array (n_seconds, n_seconds) or None
    """

    def __init__(self, model, fixed_features, rpm, load_fraction, rpm_breakpoints, load_breakpoints, table_columns,
                 total_columns, bias=None, inlet_pressure_column=None, load_range_pa=None, load_iterations=2,
                 wall_column=None, wall_response_k=None):
        self._f = torch_predictor(model)
        self._x = torch.as_tensor(np.asarray(fixed_features, dtype=float))
        self._rb = torch.as_tensor(np.asarray(rpm_breakpoints, dtype=float))
        self._lb = torch.as_tensor(np.asarray(load_breakpoints, dtype=float))
        self._i, self._w = _interval(self._rb, torch.as_tensor(np.asarray(rpm, dtype=float)))
        self._load = torch.as_tensor(np.asarray(load_fraction, dtype=float))
        self._tables = [int(c) for c in table_columns]
        self._totals = [int(c) for c in total_columns]
        self.bias = np.ones(len(self._totals)) if bias is None else np.asarray(bias, dtype=float)
        self._p = None if inlet_pressure_column is None else int(inlet_pressure_column)
        if self._p is not None:
            self._p_min, self._p_span = (torch.as_tensor(np.asarray(a, dtype=float)) for a in load_range_pa)
        self._iterations = int(load_iterations) if self._p is not None else 0
        self._wall = None if wall_column is None else int(wall_column)
        if self._wall is not None:
            self._wall_base = self._x[:, self._wall].clone()
            self._wall_response = torch.as_tensor(np.asarray(wall_response_k, dtype=float))
        self.n_cells = int(self._rb.numel() * self._lb.numel())
        self.evaluations = 0

    def _lookup(self, tables, load):
        j, f = _interval(self._lb, load)
        i, w = self._i, self._w
        low = tables[:, i, j] + f * (tables[:, i, j + 1] - tables[:, i, j])
        high = tables[:, i + 1, j] + f * (tables[:, i + 1, j + 1] - tables[:, i + 1, j])
        return (low + w * (high - low)).T

    def _predict(self, tables, load):
        x = self._x.clone()
        if self._wall is not None:
            x[:, self._wall] = self._wall_base + self._wall_response @ (load - self._load)
        local = self._lookup(tables, load)
        for k, column in enumerate(self._tables):
            x[:, column] = local[:, k]
        return self._f(x)

    def _forward(self, cells):
        tables = cells.reshape(len(self._tables), self._rb.numel(), self._lb.numel())
        load = self._load
        for _ in range(self._iterations):
            p = self._predict(tables, load)[:, self._p]
            load = torch.clamp((p - self._p_min) / self._p_span, 0.0, 1.0)
        y = self._predict(tables, load)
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

"""Batched inference of a deep ensemble's K networks as one stack (``DNNEnsemble.predict``).

Why by hand: torch runs one ``addmm`` per member and layer on the whole batch; with K members and a batch of
96,000 rows each activation (96,000 x 128 float32 = 49 MB) leaves the cache between layers, and each member
scales its inputs and un-scales its outputs in float64 on its own. Here the K members' weights are stacked
into (K, in, out) tensors, every layer is one ``baddbmm`` over a block of rows small enough to stay in cache
(``ROWS_PER_BLOCK``), the inputs are scaled once (the members' input scalers are fitted on the same rows, so
they are equal; checked), and each member's output scaler is folded into its output layer. The arithmetic is
float32 throughout, as in each member's own ``predict`` up to the output scaling (relative differences of
order 1e-7). ``benchmarks/ensemble_inference.py`` compares both paths.
"""

from __future__ import annotations

import numpy as np
import torch

from surrogate.models.network import ACTIVATIONS

__all__ = ["ROWS_PER_BLOCK", "StackedNetworks"]

#: In-place versions of the activations (the block's pre-activation is not needed again).
_IN_PLACE = {"relu": torch.relu_, "tanh": torch.tanh_, "silu": lambda h: torch.nn.functional.silu(h, inplace=True)}

#: Rows per block: 2,048 rows x 128 float32 activations x 3 members = 3 MB, near a core's 2 MB L2.
ROWS_PER_BLOCK = 2048


def _one(values, what):
    """The single value shared by every member, or a clear error."""
    distinct = set(values)
    if len(distinct) != 1:
        raise ValueError(f"the members differ in {what}: {sorted(map(str, distinct))}; stacked inference needs one")
    return distinct.pop()


class StackedNetworks:
    """The fitted networks and scalers of K ``DNNRegressor`` members of one architecture, for inference.

    Parameters
    ----------
    members : sequence of surrogate.models.dnn.DNNRegressor
        Fitted members with the same layer shapes, activation, target transform and input scaler (checked).
    """

    def __init__(self, members):
        networks = [m.network_ for m in members]
        _one((tuple(tuple(d.linear.weight.shape) for d in net.layers()) for net in networks), "layer shapes")
        self.activation = _one((getattr(net, "activation", "relu") for net in networks), "activation")
        self.log_target = _one((m.target_transform for m in members), "target_transform") == "log"
        first = members[0].x_scaler_
        if not all(np.array_equal(m.x_scaler_.scale_, first.scale_) and
                   np.array_equal(m.x_scaler_.offset_, first.offset_) for m in members):
            raise ValueError("the members' input scalers differ (fitted on different rows); stacked inference "
                             "needs one")
        self.x_scale, self.x_offset = first.scale_, first.offset_
        layers = list(zip(*(net.layers() for net in networks)))  # per layer: that layer of every network
        with torch.no_grad():
            weights_t = [torch.stack([d.linear.weight.detach().t() for d in layer]).double() for layer in layers]
            biases = [torch.stack([d.linear.bias.detach() for d in layer]).unsqueeze(1).double() for layer in layers]
            # output scaler folded in: y = (z - offset) / scale = h (W / scale) + (b - offset) / scale
            y_scale = torch.from_numpy(np.stack([m.y_scaler_.scale_ for m in members])).unsqueeze(1)
            y_offset = torch.from_numpy(np.stack([m.y_scaler_.offset_ for m in members])).unsqueeze(1)
            weights_t[-1] = weights_t[-1] / y_scale
            biases[-1] = (biases[-1] - y_offset) / y_scale
        self.weights_t = [w.float().contiguous() for w in weights_t]
        self.biases = [b.float().contiguous() for b in biases]
        self.n_members = len(members)

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Every member's prediction [original units]: ``X`` (n, n_inputs) -> (K, n, n_outputs) float32."""
        x = torch.from_numpy(np.ascontiguousarray(X * self.x_scale + self.x_offset, dtype=np.float32))
        n = x.shape[0]
        out = torch.empty((self.n_members, n, self.weights_t[-1].shape[2]), dtype=torch.float32)
        act = _IN_PLACE.get(self.activation, ACTIVATIONS[self.activation])
        last = len(self.weights_t) - 1
        with torch.inference_mode():
            for start in range(0, n, ROWS_PER_BLOCK):
                h = x[start:start + ROWS_PER_BLOCK].expand(self.n_members, -1, -1)
                for i in range(last):
                    h = act(torch.baddbmm(self.biases[i], h, self.weights_t[i]))
                block = out[:, start:start + ROWS_PER_BLOCK]
                torch.baddbmm(self.biases[last], h, self.weights_t[last], out=block)
                if self.log_target:
                    block.exp_()
        return out.numpy()

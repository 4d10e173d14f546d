"""Hand-written backpropagation of the MSE loss through the MLP, on one flat parameter buffer.

Why: at the paper's batch size of 16 the network is so small that each Adam update is dominated by
per-operation framework overhead, not arithmetic. Autograd plus ``torch.optim.Adam`` costs about 600 us
per update on one CPU core here (about 180 s for the paper's 300,000 updates). This module cuts the work
per update to the minimum number of tensor operations:

* forward: one ``addmm`` and one in-place ReLU per layer, keeping the activations;
* backward of ``mean((yhat - y)^2)`` by the chain rule: per layer ``dW = g^T a``, ``db = sum(g)``,
  ``g <- (g W) * [a > 0]`` (``threshold_backward``), writing into preallocated gradient views;
* the parameters of all layers are views into one contiguous buffer, their gradients views into another,
  so ``torch.optim.Adam(fused=True)`` updates each contiguous run of trainable layers as a single tensor.

The maths is exactly that of autograd on ``F.mse_loss`` (a test compares the gradients). A layer is trained
iff its parameters have ``requires_grad=True``; frozen layers get no gradient and are never written, and
backpropagation stops below the lowest trainable layer.

``FlatMLP.release()`` gives every parameter its own storage back after training.
"""

from __future__ import annotations

import torch

from surrogate.models.network import MLP

__all__ = ["FlatMLP"]

_threshold_backward = torch.ops.aten.threshold_backward


class FlatMLP:
    """Bind an ``MLP``'s parameters to a flat buffer; compute MSE gradients into a flat gradient buffer."""

    def __init__(self, net: MLP):
        self.net = net
        lins = [layer.linear for layer in net.layers()]
        self.trainable = []
        for name, lin in zip(net.layer_names, lins):
            if lin.weight.requires_grad != lin.bias.requires_grad:
                raise ValueError(f"layer {name}: weight and bias must be both trainable or both frozen")
            self.trainable.append(lin.weight.requires_grad)
        if not any(self.trainable):
            raise ValueError("every layer is frozen; nothing to train")
        ref = lins[0].weight
        total = sum(lin.weight.numel() + lin.bias.numel() for lin in lins)
        self.flat = torch.empty(total, dtype=ref.dtype, device=ref.device)
        self.grad = torch.zeros(total, dtype=ref.dtype, device=ref.device)
        self.W, self.Wt, self.b, self.gW, self.gb = [], [], [], [], []
        bounds = []  # (start, end) of each layer in the flat buffer
        o = 0
        with torch.no_grad():
            for lin in lins:
                start = o
                for p, store_p, store_g in ((lin.weight, self.W, self.gW), (lin.bias, self.b, self.gb)):
                    n = p.numel()
                    view = self.flat[o:o + n].view_as(p)
                    view.copy_(p)
                    p.data = view  # the module's parameter now aliases the flat buffer
                    gview = self.grad[o:o + n].view_as(p)
                    if p.requires_grad:
                        p.grad = gview  # so net.parameters() show the gradients, as after autograd
                    store_p.append(view)
                    store_g.append(gview)
                    o += n
                bounds.append((start, o))
        self.Wt = [w.t() for w in self.W]
        self.lowest = self.trainable.index(True)
        # Contiguous runs of trainable layers -> one optimiser tensor each.
        self.segments = []
        i = 0
        while i < len(lins):
            if not self.trainable[i]:
                i += 1
                continue
            j = i
            while j + 1 < len(lins) and self.trainable[j + 1]:
                j += 1
            a, e = bounds[i][0], bounds[j][1]
            seg = torch.nn.Parameter(self.flat[a:e])  # shares storage with self.flat
            seg.grad = self.grad[a:e]
            self.segments.append(seg)
            i = j + 1

    @torch.no_grad()
    def backward(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Write d mean((net(x) - y)^2) / d params into the gradient buffer; return the sum of squared errors."""
        W, Wt, b, gW, gb = self.W, self.Wt, self.b, self.gW, self.gb
        last = len(W) - 1
        acts = [x]
        h = x
        for i in range(last):
            h = torch.addmm(b[i], h, Wt[i]).relu_()
            acts.append(h)
        d = torch.addmm(b[last], h, Wt[last]).sub_(y)
        sse = torch.dot(d.view(-1), d.view(-1))
        g = d.mul_(2.0 / d.numel())
        trainable, lowest = self.trainable, self.lowest
        for i in range(last, lowest - 1, -1):
            if trainable[i]:
                torch.mm(g.t(), acts[i], out=gW[i])
                torch.sum(g, 0, out=gb[i])
            if i > lowest:
                g = _threshold_backward(torch.mm(g, W[i]), acts[i], 0)
        return sse

    def release(self) -> None:
        """Give each module parameter its own storage again and drop the gradient views."""
        with torch.no_grad():
            for layer in self.net.layers():
                for p in (layer.linear.weight, layer.linear.bias):
                    p.data = p.data.clone()
                    p.grad = None
        self.segments = []

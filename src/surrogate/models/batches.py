"""In-memory mini-batches for the DNN: shuffle an index tensor once per epoch and slice.

``ShuffledChunks`` is the iterable handed to the Lightning ``Trainer`` instead of a ``DataLoader``: there is
no per-sample ``__getitem__`` and no collation. Each epoch draws one permutation from its own
``torch.Generator`` (reproducible, no global RNG), gathers the shuffled copy of X and y, and yields chunks of
``batch_size * batches_per_chunk`` rows. The training step then slices each chunk into batches of
``batch_size`` rows, so the updates are exactly those of a shuffled batch-``batch_size`` epoch (the last
batch is smaller when ``n`` is not a multiple, as in Keras).
"""

from __future__ import annotations

import math

import torch

__all__ = ["ShuffledChunks"]


class ShuffledChunks:
    def __init__(self, X: torch.Tensor, y: torch.Tensor, batch_size: int, batches_per_chunk: int,
                 generator: torch.Generator, shuffle: bool = True):
        if len(X) != len(y):
            raise ValueError(f"X has {len(X)} rows but y has {len(y)}")
        self.X, self.y = X, y
        self.batch_size = batch_size
        self.chunk_rows = batch_size * batches_per_chunk
        self.generator = generator
        self.shuffle = shuffle

    def __len__(self) -> int:
        return math.ceil(len(self.X) / self.chunk_rows)

    def __iter__(self):
        n = len(self.X)
        if self.shuffle:
            perm = torch.randperm(n, generator=self.generator)
            X, y = self.X[perm], self.y[perm]
        else:
            X, y = self.X, self.y
        for start in range(0, n, self.chunk_rows):
            yield X[start:start + self.chunk_rows], y[start:start + self.chunk_rows]

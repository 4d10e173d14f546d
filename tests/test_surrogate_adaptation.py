"""Adaptation beyond the paper: L2-SP toward the pretrained weights, early stopping on held-out rows, and an
ensemble adapted member by member (DNNRegressor.fit_transfer, DNNEnsemble.fit_transfer)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from surrogate.models.dnn import DNNRegressor
from surrogate.models.ensemble import DNNEnsemble


def _net_params(model):
    return torch.cat([p.detach().flatten() for p in model.network_.parameters()])


@pytest.fixture(scope="module")
def pretrained(tiny_data):
    X, y, _, _ = tiny_data
    return DNNRegressor(hidden_layers=2, units=8, epochs=3, batch_size=16, random_state=0, num_threads=1,
                        target_transform="log").fit(X, y)


def test_l2sp_anchor_holds_the_weights_near_the_pretrained_ones(pretrained, tiny_data):
    import copy

    _, _, Xn, yn = tiny_data
    w0 = _net_params(pretrained)
    free = copy.deepcopy(pretrained).fit_transfer(Xn, yn * 1.3, freeze=(), epochs=20, random_state=1)
    held = copy.deepcopy(pretrained).fit_transfer(Xn, yn * 1.3, freeze=(), epochs=20, random_state=1,
                                                  anchor_strength=10.0)
    moved_free = float((_net_params(free) - w0).norm())
    moved_held = float((_net_params(held) - w0).norm())
    assert moved_free > 0 and moved_held < 0.5 * moved_free  # the penalty pulls toward w0


def test_transfer_early_stopping_keeps_the_best_held_out_epoch(pretrained, tiny_data):
    import copy

    _, _, Xn, yn = tiny_data
    model = copy.deepcopy(pretrained).fit_transfer(Xn[:40], yn[:40] * 1.3, freeze=(), epochs=30,
                                                   validation=(Xn[40:], yn[40:] * 1.3), early_stopping_patience=3,
                                                   random_state=2)
    curve = model.transfer_stop_loss_curve_
    assert model.transfer_best_epoch_ == int(np.argmin(curve)) + 1
    assert len(curve) <= 30 and (len(curve) == 30 or len(curve) - model.transfer_best_epoch_ == 3)
    with pytest.raises(ValueError, match="validation"):
        copy.deepcopy(pretrained).fit_transfer(Xn, yn, freeze=(), early_stopping_patience=3)
    with pytest.raises(ValueError, match="anchor_strength"):
        copy.deepcopy(pretrained).fit_transfer(Xn, yn, freeze=(), anchor_strength=-1.0)


def test_ensemble_adapts_member_by_member_and_keeps_a_spread(tiny_data):
    X, y, Xn, yn = tiny_data
    ens = DNNEnsemble(n_members=2, hidden_layers=2, units=8, epochs=2, random_state=0, num_threads=1,
                      target_transform="log").fit(X, y)
    before = [_net_params(m) for m in ens.members_]
    hl0 = [m.network_.HL0.linear.weight.detach().clone() for m in ens.members_]
    assert ens.fit_transfer(Xn, yn * 1.2, freeze=("HL0",), epochs=2, random_state=3) is ens
    for m, w, w_hl0 in zip(ens.members_, before, hl0):
        assert m.frozen_layers_ == ("HL0",) and not torch.equal(_net_params(m), w)
        assert torch.equal(m.network_.HL0.linear.weight, w_hl0)  # the frozen layer is bit-identical
    mean, std = ens.predict(Xn, return_std=True)
    assert np.all(std >= 0) and np.any(std > 0)

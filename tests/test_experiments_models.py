"""Every model of conf/model fits and predicts on a tiny set, built from its config as run(cfg) builds it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest


from experiments.compose import compose_config  # noqa: E402
from experiments.pipeline import evaluate, instantiate_model, split_seeds  # noqa: E402

MODELS = sorted(p.stem for p in (Path(__file__).resolve().parents[1] / "conf" / "model").glob("*.yaml"))
FAST = {"dnn": ["model.epochs=2", "model.num_threads=1"]}


@pytest.mark.parametrize("name", MODELS)
def test_every_configured_model_fits_and_predicts_in_original_units(name, tiny_data):
    from experiments.data import DatasetRef, ModelData

    X, y, Xt, yt = tiny_data
    cfg = compose_config([f"model={name}", *FAST.get(name, [])])
    model = instantiate_model(cfg.model, split_seeds(cfg.seed)["model"])
    model.fit(X, y)
    ref = DatasetRef("tiny", Path("tiny.h5"), "0" * 64, "k")
    targets = tuple(f"y{j}_nm" for j in range(y.shape[1]))
    test = ModelData(ref, Xt, yt, np.repeat([1, 2], len(Xt) // 2), tuple(f"x{j}" for j in range(X.shape[1])), targets)
    table, timing = evaluate(model, test)
    assert timing.y_pred.shape == yt.shape and np.isfinite(timing.y_pred).all()
    assert set(table) == set(targets)
    # predictions are in the units of y (hundreds or more), not in the scaled space
    assert np.median(np.abs(timing.y_pred)) > 10
    assert all(np.isfinite(row["mape"]) for row in table.values())

"""``target_transform``: the paper's scaling of y (``none``) or of ln y (``log``), for every model."""

import numpy as np
import pytest

from surrogate.registry import make_model
from surrogate.synthetic import make_engine_like


@pytest.fixture(scope="module")
def data():
    X, y = make_engine_like(600, random_state=3)
    return X, y


@pytest.mark.parametrize("name", ["lm", "knn", "dt"])
def test_log_transform_predicts_in_original_units(name, data):
    X, y = data
    X_new = make_engine_like(200, random_state=4)[0]
    plain = make_model(name, random_state=0).fit(X, y)
    logged = make_model(name, random_state=0, target_transform="log").fit(X, y)
    p_plain, p_log = plain.predict(X_new), logged.predict(X_new)
    assert np.all(p_log > 0.0)  # exp of anything is positive: no negative NO or CO predictions
    # the same data scale: medians agree within a factor 2, and the two transforms really differ
    assert np.allclose(np.median(p_log, axis=0), np.median(p_plain, axis=0), rtol=0.5)
    assert not np.allclose(p_log, p_plain)
    # a model fitted on ln y directly, exponentiated, is what the log transform gives
    direct = make_model(name, random_state=0).fit(X, np.log(y))
    assert np.allclose(np.exp(direct.predict(X_new)), p_log, rtol=1e-9)


def test_dnn_log_transform_and_transfer(data):
    X, y = data
    model = make_model("dnn", random_state=0, epochs=2, target_transform="log", num_threads=1).fit(X, y)
    assert np.all(model.predict(X) > 0.0)
    model.fit_transfer(X[:100], y[:100], epochs=1)
    assert np.all(np.isfinite(model.predict(X)))


def test_bad_transform_and_non_positive_targets_are_named(data):
    X, y = data
    with pytest.raises(ValueError, match=r"target_transform = 'sqrt' is not allowed: expected one of \('none', 'log'\)"):
        make_model("lm", target_transform="sqrt").fit(X, y)
    y_bad = y.copy()
    y_bad[5, 2] = 0.0
    with pytest.raises(ValueError, match=r"strictly positive targets; y\[5, 2\] = "):
        make_model("lm", target_transform="log").fit(X, y_bad)

import numpy as np
import pytest
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import MinMaxScaler, StandardScaler

from surrogate.scaling import MinMaxStandardScaler


def _data():
    rng = np.random.default_rng(1)
    return rng.normal(size=(100, 4)) * [1.0, 10.0, 1e3, 1e-3] + [0.0, 5.0, 300.0, 1.0]


def test_transform_equals_sklearn_minmax_then_standard():
    X = _data()
    ref = make_pipeline(MinMaxScaler(), StandardScaler()).fit(X)
    ours = MinMaxStandardScaler().fit(X)
    np.testing.assert_allclose(ours.transform(X), ref.transform(X), rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours.transform(X).mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(ours.transform(X).std(axis=0), 1.0, atol=1e-12)


def test_round_trip_returns_original_values():
    X = _data()
    s = MinMaxStandardScaler().fit(X)
    np.testing.assert_allclose(s.inverse_transform(s.transform(X)), X, rtol=1e-12, atol=1e-12)
    Xnew = X[:3] * 1.2  # out-of-range values map and map back too
    np.testing.assert_allclose(s.inverse_transform(s.transform(Xnew)), Xnew, rtol=1e-12)


def test_constant_column_stays_finite():
    X = _data()
    X[:, 2] = 7.0
    s = MinMaxStandardScaler().fit(X)
    Z = s.transform(X)
    assert np.isfinite(Z).all()
    np.testing.assert_allclose(s.inverse_transform(Z)[:, 2], 7.0)


def test_wrong_number_of_columns_is_rejected():
    s = MinMaxStandardScaler().fit(_data())
    with pytest.raises(ValueError, match="3 features.*fitted with 4"):
        s.transform(np.zeros((2, 3)))

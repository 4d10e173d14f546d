"""DNNEnsemble: K independently seeded DNNRegressor members, mean prediction, the members' spread."""

import numpy as np
import pytest
from sklearn.base import clone

from surrogate.models.dnn import DNNRegressor
from surrogate.models.ensemble import DNNEnsemble

FAST = {"hidden_layers": 2, "units": 8, "epochs": 3, "batch_size": 32, "num_threads": 1}


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(0)
    X = rng.uniform(0, 1, (400, 4))
    y = np.column_stack([1 + X[:, 0] + X[:, 1] ** 2, 2 + np.sin(3 * X[:, 2]), 5 + X[:, 3] * X[:, 0]])
    return X, y


@pytest.fixture(scope="module")
def fitted(data):
    X, y = data
    return DNNEnsemble(n_members=3, random_state=7, **FAST).fit(X, y)


def test_mean_prediction_is_the_mean_of_independently_seeded_members(fitted, data):
    X, _ = data
    assert len(fitted.members_) == 3 and len(set(fitted.member_seeds_)) == 3
    stack = np.stack([m.predict(X) for m in fitted.members_])
    np.testing.assert_allclose(fitted.predict(X), stack.mean(axis=0))
    assert not np.allclose(stack[0], stack[1])  # different seeds, different networks


def test_return_std_is_the_members_spread_per_output(fitted, data):
    X, _ = data
    mean, std = fitted.predict(X[:50], return_std=True)
    assert mean.shape == std.shape == (50, 3)
    stack = np.stack([m.predict(X[:50]) for m in fitted.members_])
    np.testing.assert_allclose(std, stack.std(axis=0))
    assert (std > 0).all()
    one = DNNEnsemble(n_members=1, random_state=7, **FAST).fit(*data)
    assert (one.predict(X[:5], return_std=True)[1] == 0).all()


def test_member_k_is_the_dnn_of_its_seed_and_the_seeds_do_not_depend_on_k(fitted, data):
    X, y = data
    solo = DNNRegressor(random_state=fitted.member_seeds_[1], **FAST).fit(X, y)
    np.testing.assert_array_equal(solo.predict(X), fitted.members_[1].predict(X))
    bigger = DNNEnsemble(n_members=4, random_state=7, **FAST)
    bigger.fit(X, y)
    assert bigger.member_seeds_[:3] == fitted.member_seeds_


def test_parallel_members_equal_sequential_members(fitted, data):
    X, y = data
    par = DNNEnsemble(n_members=3, n_jobs=2, random_state=7, **FAST).fit(X, y)
    np.testing.assert_array_equal(par.predict(X), fitted.predict(X))


def test_sklearn_contract_and_bad_parameters(data):
    model = DNNEnsemble(n_members=2, random_state=0, **FAST)
    params = model.get_params()
    assert params["n_members"] == 2 and params["units"] == 8
    assert clone(model).get_params() == params
    with pytest.raises(ValueError, match="n_members"):
        DNNEnsemble(n_members=0).fit(*data)


def test_the_ensemble_takes_every_dnn_parameter_plus_its_own():
    """DNNEnsemble repeats DNNRegressor's constructor (scikit-learn reads explicit signatures): keep them in step,
    defaults included, so a parameter added to the DNN cannot be missing from the ensemble."""
    import inspect

    from surrogate.models.dnn import DNNRegressor
    from surrogate.models.ensemble import DNNEnsemble

    dnn = {k: p.default for k, p in inspect.signature(DNNRegressor.__init__).parameters.items() if k != "self"}
    ens = {k: p.default for k, p in inspect.signature(DNNEnsemble.__init__).parameters.items() if k != "self"}
    assert set(ens) - set(dnn) == {"n_members", "n_jobs"} and set(dnn) <= set(ens)
    assert {k: ens[k] for k in dnn} == dnn

"""DNNEnsemble: K independently seeded DNNRegressor members, mean prediction, the members' spread."""

import numpy as np
import pytest
from sklearn.base import clone

from surrogate.models.dnn import DNNRegressor
from surrogate.models.ensemble import DNNEnsemble

FAST = {"hidden_layers": 2, "units": 8, "epochs": 3, "batch_size": 32, "num_threads": 1}
# the ensemble runs its members as one float32 stack with the output scaler folded into the last layer
# (surrogate.models.stacked): its predictions equal the members' own to a few float32 ulps (eps 1.2e-7)
FLOAT32_RTOL = 2e-6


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
    np.testing.assert_allclose(fitted.predict(X), stack.mean(axis=0), rtol=FLOAT32_RTOL)
    assert not np.allclose(stack[0], stack[1])  # different seeds, different networks


def test_return_std_is_the_members_spread_per_output(fitted, data):
    X, _ = data
    mean, std = fitted.predict(X[:50], return_std=True)
    assert mean.shape == std.shape == (50, 3)
    stack = np.stack([m.predict(X[:50]) for m in fitted.members_])
    np.testing.assert_allclose(std, stack.std(axis=0), rtol=0, atol=FLOAT32_RTOL * np.abs(mean).max())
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


def test_the_stacked_prediction_follows_changed_weights_and_survives_pickling(data):
    import pickle

    import torch

    X, y = data
    model = DNNEnsemble(n_members=2, random_state=3, **FAST).fit(X, y)
    before = model.predict(X)
    with torch.no_grad():
        model.members_[0].network_.HL0.linear.weight.mul_(1.5)  # in place: the stacked copy must be rebuilt
    after = model.predict(X)
    stack = np.stack([m.predict(X) for m in model.members_])
    np.testing.assert_allclose(after, stack.mean(axis=0), rtol=FLOAT32_RTOL)
    assert not np.allclose(after, before)
    model.fit_transfer(X[:100], y[:100], freeze=("HL0",), epochs=1)
    np.testing.assert_allclose(model.predict(X), np.stack([m.predict(X) for m in model.members_]).mean(axis=0),
                               rtol=FLOAT32_RTOL)
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(model)).predict(X), model.predict(X))


def test_stacked_inference_refuses_members_of_different_architectures(data):
    from surrogate.models.stacked import StackedNetworks

    X, y = data
    a = DNNRegressor(random_state=0, **FAST).fit(X, y)
    b = DNNRegressor(random_state=0, **{**FAST, "units": 4}).fit(X, y)
    with pytest.raises(ValueError, match="layer shapes"):
        StackedNetworks([a, b])
    c = DNNRegressor(random_state=0, **FAST).fit(X[:200], y[:200])  # scalers fitted on other rows
    with pytest.raises(ValueError, match="input scalers"):
        StackedNetworks([a, c])

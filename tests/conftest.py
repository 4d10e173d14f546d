"""Test settings for the surrogate tests: one torch thread (the CI machine has 2 shared cores)."""

import numpy as np
import pytest


def pytest_configure(config):
    try:
        import torch
    except ImportError:  # surrogate tests are skipped without the ml extra
        return
    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def tiny_data():
    """200 training and 50 test points of the synthetic 10 -> 5 map (outputs in the hundreds or more)."""
    from surrogate.synthetic import make_engine_like

    X, y = make_engine_like(250, random_state=0)
    return X[:200], y[:200], X[200:], y[200:]

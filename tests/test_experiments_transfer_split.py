"""The transfer points (paper §3.5: one drive cycle of test-data-2) are disjoint from the evaluation points."""

import numpy as np
import pytest


from experiments.data import DatasetError, DatasetRef, ModelData  # noqa: E402
from experiments.pipeline import split_adaptation  # noqa: E402


def _data(case_ids, points_per_case=1500):
    case_id = np.repeat(np.asarray(case_ids), points_per_case)
    n = case_id.size
    rng = np.random.default_rng(0)
    ref = DatasetRef(name="test-data-2", path=None, sha256="", key="")
    return ModelData(ref=ref, X=rng.random((n, 10)), y=rng.random((n, 5)) + 1.0, case_id=case_id,
                     inputs=tuple(f"x{i}" for i in range(10)), targets=tuple(f"y{i}" for i in range(5)))


def test_adaptation_is_one_whole_case_and_disjoint_from_the_evaluation_points():
    data = _data([177750, 102039, 164569, 141774])
    adapt, held = split_adaptation(data, 1, "test-data-2")
    assert len(adapt.X) == 1500 and set(adapt.case_id) == {177750}
    assert set(adapt.case_id).isdisjoint(held.case_id)
    assert len(adapt.X) + len(held.X) == len(data.X)
    # no row of the adaptation set appears among the evaluation rows
    rows = {r.tobytes() for r in adapt.X}
    assert not any(r.tobytes() in rows for r in held.X)


@pytest.mark.parametrize("k", [0, 4, -1])
def test_adaptation_must_leave_a_case_to_evaluate_on(k):
    with pytest.raises(DatasetError, match=r"transfer.adapt_cases = "):
        split_adaptation(_data([1, 2, 3, 4], 10), k, "test-data-2")

import math

import numpy as np
import pytest

from surrogate.metrics import flatten_metrics, mae, mape, pearson_r, per_output_metrics, rmse

Y = np.array([1.0, 2.0, 4.0, 5.0])
P = np.array([2.0, 2.0, 3.0, 6.0])


def test_values_against_hand_computation():
    # errors: 1, 0, -1, 1 ; |e|/y = 1, 0, 0.25, 0.2
    assert mae(Y, P) == pytest.approx(0.75)
    assert rmse(Y, P) == pytest.approx(math.sqrt(3 / 4))
    assert mape(Y, P) == pytest.approx(100 * (1 + 0 + 0.25 + 0.2) / 4)
    # r: y - 3 = (-2,-1,1,2), p - 3.25 = (-1.25,-1.25,-0.25,2.75)
    num = 2.5 + 1.25 - 0.25 + 5.5
    den = math.sqrt(10 * (1.5625 * 2 + 0.0625 + 7.5625))
    assert pearson_r(Y, P) == pytest.approx(num / den)


def test_perfect_and_anticorrelated_predictions():
    assert pearson_r(Y, 3 * Y + 1) == pytest.approx(1.0)
    assert pearson_r(Y, -Y) == pytest.approx(-1.0)
    assert mape(Y, Y) == 0.0 and mae(Y, Y) == 0.0 and rmse(Y, Y) == 0.0


def test_two_d_inputs_give_one_value_per_output():
    y2 = np.column_stack([Y, 10 * Y])
    p2 = np.column_stack([P, 10 * Y])
    np.testing.assert_allclose(mape(y2, p2), [mape(Y, P), 0.0])
    np.testing.assert_allclose(mae(y2, p2), [0.75, 0.0])
    np.testing.assert_allclose(pearson_r(y2, p2), [pearson_r(Y, P), 1.0])


def test_per_output_table_and_flattened_names():
    y2 = np.column_stack([Y, 10 * Y])
    p2 = np.column_stack([P, 10 * P])
    table = per_output_metrics(y2, p2, ["no_ppm", "co_ppm"])
    assert set(table) == {"no_ppm", "co_ppm"}
    assert table["co_ppm"]["mae"] == pytest.approx(7.5)
    assert table["no_ppm"]["mape"] == pytest.approx(mape(Y, P))
    flat = flatten_metrics(table, "test_1a")
    assert flat["test_1a/mape/co_ppm"] == pytest.approx(mape(Y, P))
    assert len(flat) == 8


def test_bad_inputs_raise_value_errors_that_say_why():
    with pytest.raises(ValueError, match="zero"):
        mape(np.array([0.0, 1.0]), np.array([1.0, 1.0]))
    with pytest.raises(ValueError, match="shape"):
        mae(Y, P[:3])
    with pytest.raises(ValueError, match="NaN"):
        rmse(Y, np.array([1.0, np.nan, 1.0, 1.0]))
    with pytest.raises(ValueError, match="2 output_names given for 1"):
        per_output_metrics(Y[:, None], P[:, None], ["a", "b"])


def test_constant_prediction_gives_nan_r():
    assert math.isnan(pearson_r(Y, np.full(4, 2.0)))

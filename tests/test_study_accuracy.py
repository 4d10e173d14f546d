"""Accuracy of the DNN surrogate on real pMODES data, on a reduced protocol (slow: ~2-4 min on 2 cores).

The reduced protocol: the first 16 cases of train-data-1 (24,000 points), 20 epochs, batch 16, evaluated on
all of test-data-1a and test-data-1b, every dataset simulated by pMODES into a temporary directory. The
bounds are what this protocol reaches with margin (measured values in the comments); the full protocol's
numbers are in the README and the closing notes. They fail on a broken scaler, a mis-ordered column list,
an untrained network or a simulator whose targets stop being functions of the inputs.
"""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.slow

from experiments import analysis  # noqa: E402
from experiments.compose import compose_config  # noqa: E402
from experiments.pipeline import run  # noqa: E402

#: (min r, max MAPE %) per target and test set for the reduced protocol; measured (r, MAPE) in the comments.
#: CO on test-data-1a is the hard case: its few rich, high-load seconds (CO up to 4 %) lie outside what 16
#: training cases cover, so r there is low (0.20) while its MAPE is bounded.
BOUNDS = {
    "test_1a": {
        "exhaust_temperature_k": (0.95, 4.0),   # 0.976, 2.3 %
        "exhaust_pressure_pa": (0.97, 0.1),     # 0.992, 0.037 %
        "no_ppm": (0.90, 45.0),                 # 0.944, 30 %
        "co_ppm": (-1.0, 60.0),                 # 0.196, 38 %
        "torque_nm": (0.98, 10.0),              # 0.991, 6.3 %
    },
    "test_1b": {
        "exhaust_temperature_k": (0.97, 3.0),   # 0.988, 1.8 %
        "exhaust_pressure_pa": (0.97, 0.15),    # 0.991, 0.053 %
        "no_ppm": (0.92, 35.0),                 # 0.964, 21 %
        "co_ppm": (0.98, 15.0),                 # 0.995, 8.7 %
        "torque_nm": (0.99, 7.0),               # 0.997, 4.2 %
    },
}


def test_dnn_on_a_reduced_real_study(tmp_path):
    uri = f"sqlite:///{tmp_path}/mlruns/mlflow.db"
    cfg = compose_config(["model=dnn", "model.epochs=20", "dataset.limit=16", "simulator.quiet=true",
                          f"paths.data_dir={tmp_path / 'data'}", f"paths.output_dir={tmp_path / 'out'}",
                          f"tracking.uri={uri}", "tracking.experiment_name=accuracy"])
    run(cfg)
    tidy = analysis.tidy_metrics(analysis.runs("accuracy", uri))
    for test_set, bounds in BOUNDS.items():
        r = analysis.metric_table(tidy, test_set, "r").iloc[-1]
        mape = analysis.metric_table(tidy, test_set, "mape").iloc[-1]
        for target, (r_min, mape_max) in bounds.items():
            assert r[target] > r_min, (test_set, target, float(r[target]))
            assert mape[target] < mape_max, (test_set, target, float(mape[target]))

"""DNN training and inference speed under the paper's protocol (not a test).

Protocol (paper §3.1): 10 -> 6 x Dense(16, ReLU) -> 5, Adam, MSE, 50 epochs, batch size 16, on 96,000
training points: 6,000 Adam updates per epoch, 300,000 in all. Paper: about 1,000 s on an NVIDIA P100.
Target (docs/design.md §5): at most 120 s on 2 CPU cores; inference at most 1 us per configuration in a batch
and at most 50 us for a single configuration (paper: 16 us per configuration).

Data: until the pMODES datasets exist, ``surrogate.synthetic.make_engine_like`` stands in - a smooth,
nonlinear, strictly positive 10 -> 5 map with the study's shape (see its docstring). The protocol and the
code path (scaling, Lightning, batches, Adam) are those a real dataset gets; only the numbers differ.

``--measure-epochs K`` (K >= 3) trains K epochs and projects the 50-epoch time as
``setup + 50 x mean epoch`` (labelled ``projected`` with ``measured_epochs`` = K); by default all epochs
are measured. ``--json`` prints a JSON object as the last line.

    PYTHONPATH=src python benchmarks/dnn_training.py --json
    PYTHONPATH=src python benchmarks/dnn_training.py --measure-epochs 3 --json
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import sys
import time


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=96_000, help="training points (paper: 96,000)")
    ap.add_argument("--epochs", type=int, default=50, help="protocol epochs (paper: 50)")
    ap.add_argument("--batch-size", type=int, default=16, help="batch size (paper: 16)")
    ap.add_argument("--measure-epochs", type=int, default=None,
                    help="train only this many epochs (>= 3) and project to --epochs")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (1 is fastest for this tiny net)")
    ap.add_argument("--backend", default="manual", choices=["manual", "autograd"])
    ap.add_argument("--n-test", type=int, default=6_000, help="batch size for the inference timing")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print a JSON object as the last line")
    args = ap.parse_args(argv)

    import numpy as np
    import torch

    from surrogate.metrics import per_output_metrics
    from surrogate.models.dnn import DNNRegressor
    from surrogate.synthetic import OUTPUT_NAMES, make_engine_like
    from surrogate.timing import single_config_latency, time_fit, time_predict

    torch.set_num_threads(args.threads)
    measured = args.epochs if args.measure_epochs is None else args.measure_epochs
    if measured < args.epochs and measured < 3:
        ap.error("--measure-epochs must be at least 3 to project")
    measured = min(measured, args.epochs)

    X, y = make_engine_like(args.n, random_state=args.seed)
    Xt, yt = make_engine_like(args.n_test, random_state=args.seed + 1)
    model = DNNRegressor(epochs=measured, batch_size=args.batch_size, backend=args.backend,
                         num_threads=args.threads, random_state=args.seed)
    fit = time_fit(model, X, y)
    epochs_s = model.epoch_wall_s_
    updates_per_epoch = math.ceil(args.n / args.batch_size)
    setup_s = fit.fit_s - sum(epochs_s)
    per_update_us = [1e6 * e / updates_per_epoch for e in epochs_s]
    if measured == args.epochs:
        protocol_s, projected = fit.fit_s, False
    else:
        protocol_s, projected = setup_s + args.epochs * statistics.mean(epochs_s), True

    batch = time_predict(model, Xt, repeats=50, warmup=5)
    single = single_config_latency(model, Xt[0], repeats=2000, warmup=50)
    table = per_output_metrics(yt, batch.y_pred, OUTPUT_NAMES, metrics=("r", "mape"))

    result = {
        "benchmark": "dnn_training",
        "data": "synthetic stand-in (surrogate.synthetic.make_engine_like)",
        "n_train": args.n, "epochs": args.epochs, "batch_size": args.batch_size, "backend": args.backend,
        "torch_threads": args.threads, "updates_per_epoch": updates_per_epoch,
        "total_updates": updates_per_epoch * args.epochs,
        "measured_epochs": measured, "projected": projected,
        "paper_protocol_s": round(protocol_s, 3),
        "fit_s_measured": round(fit.fit_s, 3), "setup_s": round(setup_s, 3),
        "epoch_s_median": round(statistics.median(epochs_s), 4),
        "per_update_us_median": round(statistics.median(per_update_us), 2),
        "per_update_us_min": round(min(per_update_us), 2), "per_update_us_max": round(max(per_update_us), 2),
        "predict_batch_size": args.n_test,
        "predict_us_per_config_batch6000" if args.n_test == 6000 else f"predict_us_per_config_batch{args.n_test}":
            round(1e6 * batch.per_config_s, 4),
        "predict_us_single": round(1e6 * single, 2),
        "final_train_mse_scaled": model.loss_curve_[-1],
        "test_r_min": min(row["r"] for row in table.values()),
        "test_mape_max_pct": max(row["mape"] for row in table.values()),
        "test_mape_pct": {k: round(v["mape"], 4) for k, v in table.items()},
        "python": platform.python_version(), "torch": torch.__version__, "numpy": np.__version__,
        "cpu": platform.processor() or platform.machine(),
    }
    label = "projected" if projected else "measured"
    print(f"DNN paper protocol ({args.epochs} epochs x {updates_per_epoch} updates, batch {args.batch_size}, "
          f"n={args.n}): {protocol_s:.1f} s ({label}; {measured} epoch(s) trained, setup {setup_s:.2f} s)")
    print(f"  per Adam update: median {result['per_update_us_median']:.1f} us")
    print(f"  inference: {1e6 * batch.per_config_s:.3f} us/config on a {args.n_test}-point batch, "
          f"{1e6 * single:.1f} us single configuration")
    print(f"  synthetic test set: min r {result['test_r_min']:.4f}, max MAPE {result['test_mape_max_pct']:.3f} %")
    if args.json:
        print(json.dumps(result))
    return result


if __name__ == "__main__":
    sys.exit(0 if main() else 1)

"""Deep-ensemble inference speed (not a test): batched prediction per configuration, with and without the
members' spread (issue 13 target: at most 1 us per configuration in a batch), and, for comparison, the
members' own ``predict`` one after another (``members_one_by_one``: the path before the stacked networks).

The members are trained for one epoch on ``surrogate.synthetic.make_engine_like`` data (inference cost does
not depend on the weights); the timing is the median of ``--repeats`` calls of ``predict`` on ``--n-test``
configurations, on ``--threads`` torch threads.

    PYTHONPATH=src python benchmarks/ensemble_inference.py --members 3 --units 48 --layers 3 --activation silu --threads 2 --json
    (experiment=accurate's ensemble)
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--members", type=int, default=3)
    ap.add_argument("--layers", type=int, default=3)
    ap.add_argument("--units", type=int, default=48)
    ap.add_argument("--activation", default="silu", help="relu | tanh | silu | gelu (experiment=accurate: silu)")
    ap.add_argument("--n-test", type=int, default=96_000, help="configurations per predict call")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    import torch

    from surrogate.models.ensemble import DNNEnsemble
    from surrogate.synthetic import make_engine_like

    torch.set_num_threads(args.threads)
    X, y = make_engine_like(4_000, random_state=0)
    Xt, _ = make_engine_like(args.n_test, random_state=1)
    model = DNNEnsemble(n_members=args.members, hidden_layers=args.layers, units=args.units, epochs=1, activation=args.activation,
                        batch_size=256, num_threads=args.threads, random_state=0, target_transform="log").fit(X, y)
    result = {"members": args.members, "layers": args.layers, "units": args.units, "activation": args.activation,
              "threads": args.threads,
              "n_test": args.n_test}
    def one_by_one(X):  # the members' own predict, one after another (the path before the stacked networks)
        return np.stack([m.predict(X) for m in model.members_]).mean(axis=0)

    calls = (("mean", lambda X: model.predict(X)), ("mean_std", lambda X: model.predict(X, return_std=True)),
             ("members_one_by_one", one_by_one))
    for label, call in calls:
        call(Xt[:100])
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            call(Xt)
            times.append(time.perf_counter() - t0)
        result[f"{label}_us_per_config"] = statistics.median(times) / args.n_test * 1e6
    print(json.dumps(result) if args.json else "\n".join(f"{k}: {v}" for k, v in result.items()))


if __name__ == "__main__":
    main()

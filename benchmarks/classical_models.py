"""Fit and predict time of each classical regressor on the paper's training size (not a test).

Each model (library defaults, one model per output via ``MultiOutputRegressor``, inputs and outputs
MinMax+Standard scaled, as in ``surrogate.models.classical``) is fitted on ``--n`` points (paper: 96,000)
and predicts a ``--n-test``-point test set (paper: 4 drive cycles = 6,000 points). Data: the synthetic
stand-in ``surrogate.synthetic.make_engine_like`` until the pMODES datasets exist.

SVR: kernel SVR training costs between O(n^2) and O(n^3) (libsvm), so a library-default SVR on 96,000
points takes hours. By default a model with a cap (``--cap svm=8000``; any model can be capped) is
*measured* at cap/4, cap/2 and cap points, a power law ``t = a n^k`` is fitted to the fit times (and,
separately, to the predict times, which grow with the number of support vectors) and extrapolated to
``--n``; such entries carry ``"projected": true``, the exponent and the measured points. The model
itself stays library-default SVR; ``--cap svm=0`` removes the cap and measures at ``--n``.

Runtime is bounded by ``--models`` (comma list of short names), ``--n`` and the caps. The full default
run (all models at 96,000 on 2 cores) takes roughly 10-15 minutes, dominated by the forests and
gradient boosting.

    PYTHONPATH=src python benchmarks/classical_models.py --n 96000 --n-jobs 2 --json
    PYTHONPATH=src python benchmarks/classical_models.py --n 6000 --models lm,rg,knn,svm --json
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time

CLASSICAL = ("lm", "rg", "knn", "svm", "dt", "rfr", "etr", "abr", "br", "gbr", "xgb", "lgbm")


def _caps(items):
    caps = {"svm": 8000}
    for item in items or []:
        name, _, value = item.partition("=")
        if name not in CLASSICAL or not value.isdigit():
            raise SystemExit(f"--cap expects NAME=N with NAME in {CLASSICAL}; got {item!r}")
        caps[name] = int(value)
    return {k: v for k, v in caps.items() if v > 0}


def _power_law(ns, ts):
    import numpy as np

    k, log_a = np.polyfit(np.log(ns), np.log(ts), 1)
    return float(k), float(np.exp(log_a))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=96_000, help="training points (paper: 96,000)")
    ap.add_argument("--n-test", type=int, default=6_000, help="test points for the predict timing")
    ap.add_argument("--models", default=",".join(CLASSICAL), help="comma-separated short names")
    ap.add_argument("--n-jobs", type=int, default=None, help="n_jobs for every model (default: library default)")
    ap.add_argument("--cap", action="append", metavar="NAME=N",
                    help="measure NAME at N/4, N/2, N points and project to --n (default svm=8000; 0 = no cap)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print a JSON object as the last line")
    args = ap.parse_args(argv)
    models = [m.strip() for m in args.models.split(",") if m.strip()]
    bad = [m for m in models if m not in CLASSICAL]
    if bad:
        ap.error(f"unknown model(s) {bad}; choose from {CLASSICAL}")
    caps = _caps(args.cap)

    import numpy as np

    from surrogate.metrics import mape, pearson_r
    from surrogate.registry import make_model
    from surrogate.synthetic import make_engine_like
    from surrogate.timing import time_fit, time_predict

    X, y = make_engine_like(args.n, random_state=args.seed)
    Xt, yt = make_engine_like(args.n_test, random_state=args.seed + 1)
    results = {}
    t_start = time.perf_counter()
    for name in models:
        cap = caps.get(name)
        sizes = [args.n] if cap is None or args.n <= cap else [cap // 4, cap // 2, cap]
        points = []
        for size in sizes:
            model = make_model(name, random_state=args.seed, n_jobs=args.n_jobs)
            fit = time_fit(model, X[:size], y[:size])
            first = time_predict(model, Xt)
            pred = first if first.total_s > 0.5 else time_predict(model, Xt, repeats=5)
            points.append({"n_train": size, "fit_s": fit.fit_s, "predict_s": pred.total_s,
                           "mape_mean_pct": float(np.mean(mape(yt, pred.y_pred))),
                           "r_min": float(np.min(pearson_r(yt, pred.y_pred)))})
        last = points[-1]
        entry = {"n_train": args.n, "n_test": args.n_test, "projected": len(sizes) > 1,
                 "mape_mean_pct": round(last["mape_mean_pct"], 4), "r_min": round(last["r_min"], 5),
                 "accuracy_at_n_train": last["n_train"]}
        if len(sizes) > 1:
            ns = [p["n_train"] for p in points]
            k_fit, a_fit = _power_law(ns, [p["fit_s"] for p in points])
            k_pred, a_pred = _power_law(ns, [p["predict_s"] for p in points])
            entry.update({
                "fit_s": round(a_fit * args.n ** k_fit, 3), "predict_s": round(a_pred * args.n ** k_pred, 4),
                "fit_exponent": round(k_fit, 3), "predict_exponent": round(k_pred, 3),
                "measured": [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in p.items()} for p in points],
            })
        else:
            entry.update({"fit_s": round(last["fit_s"], 3), "predict_s": round(last["predict_s"], 4)})
        entry["predict_us_per_config"] = round(1e6 * entry["predict_s"] / args.n_test, 3)
        results[name] = entry
        tag = (f" (PROJECTED from n={[p['n_train'] for p in points]}, fit ~ n^{entry['fit_exponent']}, "
               f"predict ~ n^{entry['predict_exponent']})") if entry["projected"] else ""
        print(f"{name:5s} fit {entry['fit_s']:10.3f} s  predict {entry['predict_s']:9.4f} s "
              f"({entry['predict_us_per_config']:.3f} us/config)  MAPE {entry['mape_mean_pct']:.3f} %{tag}",
              flush=True)
    summary = {"benchmark": "classical_models",
               "data": "synthetic stand-in (surrogate.synthetic.make_engine_like)",
               "n_train": args.n, "n_test": args.n_test, "n_jobs": args.n_jobs, "caps": caps,
               "benchmark_wall_s": round(time.perf_counter() - t_start, 1),
               "python": platform.python_version(), "models": results}
    if args.json:
        print(json.dumps(summary))
    return summary


if __name__ == "__main__":
    sys.exit(0 if main() else 1)

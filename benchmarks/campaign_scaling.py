"""Campaign scaling benchmark: strong and weak scaling of the process and MPI executors, full-campaign estimate.

Strong scaling: a fixed set of cases on 1 .. --max-workers workers; speed-up T1/Tp and efficiency
T1/(p Tp). Weak scaling: --cases-per-worker x p cases on p workers, reported like the paper's Table 1
(minimum and maximum time per case, plus the wall time, which should stay flat). Times are the compute
span (first case start to last case end, wall clock): pool start-up and the per-worker numba warm-up are
reported apart as ``startup_s``. The estimate extrapolates a serial sample to all 250,000 cases.

Usage::

    python benchmarks/campaign_scaling.py                       # the real pmodes.drive via simulate_case
    PYTHONPATH=src:tests python benchmarks/campaign_scaling.py --simulator campaign_standin:engine_standin --json

MPI runs are started as ``mpiexec -n p+1 python -m mpi4py.futures benchmarks/campaign_scaling.py --mpi-child``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pmodes.campaign import CaseOptions, dataset_cases, estimate_campaign, run_cases
from pmodes.campaign.runner import resolve_simulator


def measure(executor, workers, n_cases, args) -> dict:
    """Run the first n_cases of --dataset on `workers` workers; timings of the run."""
    if executor == "mpi":
        return _measure_mpi(workers, n_cases, args)
    simulate_fn = resolve_simulator(args.simulator) if args.simulator else None
    cases = dataset_cases(args.dataset, limit=n_cases)
    with tempfile.TemporaryDirectory(prefix="pmodes-bench-") as tmp:
        started = time.time()
        results = run_cases(cases, Path(tmp) / "parts", executor=executor, workers=workers, quiet=True,
                            simulate_fn=simulate_fn, options=CaseOptions(duration_s=args.duration_s))
        ended = time.time()
    return _summarise(executor, workers, results, started, ended)


def _summarise(executor, workers, results, started, ended):
    ok = [r for r in results if r["ok"]]
    if not ok:
        raise RuntimeError(f"every case failed: {results[0].get('error')}")
    first, last = min(r["t_start"] for r in ok), max(r["t_end"] for r in ok)
    per_case = np.array([r["elapsed_s"] for r in ok])
    return {"executor": executor, "workers": workers, "cases": len(results), "failed": len(results) - len(ok),
            "points": int(sum(r["n_points"] for r in ok)), "span_s": last - first, "startup_s": first - started,
            "total_s": ended - started, "case_s_min": float(per_case.min()), "case_s_max": float(per_case.max()),
            "case_s_mean": float(per_case.mean()), "distinct_workers": len({r["pid"] for r in ok})}


def _measure_mpi(workers, n_cases, args):
    mpiexec = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which("mpiexec")
    if mpiexec is None:
        return {"executor": "mpi", "workers": workers, "skipped": "mpiexec not found"}
    cmd = [mpiexec, "-n", str(workers + 1), sys.executable, "-m", "mpi4py.futures", str(Path(__file__).resolve()),
           "--mpi-child", "--dataset", args.dataset, "--child-cases", str(n_cases)]
    if args.simulator:
        cmd += ["--simulator", args.simulator]
    if args.duration_s:
        cmd += ["--duration-s", str(args.duration_s)]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout_s, env=dict(os.environ))
    if run.returncode != 0:
        raise RuntimeError(f"MPI run failed: {run.stderr[-2000:]}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def _mpi_child(args):
    simulate_fn = resolve_simulator(args.simulator) if args.simulator else None
    cases = dataset_cases(args.dataset, limit=args.child_cases)
    with tempfile.TemporaryDirectory(prefix="pmodes-bench-") as tmp:
        started = time.time()
        results = run_cases(cases, Path(tmp) / "parts", executor="mpi", quiet=True, simulate_fn=simulate_fn,
                            options=CaseOptions(duration_s=args.duration_s))
        ended = time.time()
    from mpi4py import MPI

    summary = _summarise("mpi", MPI.COMM_WORLD.Get_size() - 1, results, started, ended)
    print(json.dumps(summary))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--simulator", help="module:function replacing pmodes.campaign.simulate_case (e.g. a stand-in)")
    p.add_argument("--dataset", default="train-data-1", help="cases are the first N of this dataset")
    p.add_argument("--max-workers", type=int, default=2)
    p.add_argument("--strong-cases", type=int, default=8, help="cases of the strong-scaling runs")
    p.add_argument("--cases-per-worker", type=int, default=4, help="weak scaling: cases per worker")
    p.add_argument("--executors", default="process,mpi")
    p.add_argument("--duration-s", type=int, help="simulate only the first N s of each commute")
    p.add_argument("--cores", type=int, default=4096, help="cores of the full-campaign estimate")
    p.add_argument("--timeout-s", type=int, default=1800)
    p.add_argument("--json", action="store_true")
    p.add_argument("--mpi-child", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--child-cases", type=int, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.mpi_child:
        _mpi_child(args)
        return 0
    workers = list(range(1, args.max_workers + 1))
    report = {"simulator": args.simulator or "pmodes.campaign.cases:simulate_case", "dataset": args.dataset,
              "cpu_count": os.cpu_count(), "strong": [], "weak": []}
    for executor in args.executors.split(","):
        strong = [measure(executor, w, args.strong_cases, args) for w in workers]
        base = strong[0].get("span_s")
        for row in strong:
            if "span_s" in row:
                row["speedup"] = base / row["span_s"]
                row["efficiency"] = base / (row["workers"] * row["span_s"])
        report["strong"] += strong
        report["weak"] += [measure(executor, w, args.cases_per_worker * w, args) for w in workers]
    simulate_fn = resolve_simulator(args.simulator) if args.simulator else None
    report["estimate"] = estimate_campaign(cores=args.cores, sample_cases=2, simulate_fn=simulate_fn,
                                           options=CaseOptions(duration_s=args.duration_s))
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    print(f"simulator {report['simulator']}, {report['cpu_count']} CPUs")
    print("strong scaling (fixed cases)      workers  cases  span [s]  speed-up  efficiency  start-up [s]")
    for r in report["strong"]:
        if "skipped" in r:
            print(f"  {r['executor']:8s} skipped: {r['skipped']}")
            continue
        print(f"  {r['executor']:30s} {r['workers']:7d} {r['cases']:6d} {r['span_s']:9.2f} {r['speedup']:9.2f} "
              f"{r['efficiency']:11.2f} {r['startup_s']:13.2f}")
    print("weak scaling (Table 1 style)      workers  cases  min/case [s]  max/case [s]  span [s]")
    for r in report["weak"]:
        if "skipped" in r:
            continue
        print(f"  {r['executor']:30s} {r['workers']:7d} {r['cases']:6d} {r['case_s_min']:13.3f} "
              f"{r['case_s_max']:13.3f} {r['span_s']:9.2f}")
    e = report["estimate"]
    print(f"full campaign: {e['full_cases']:,} cases on {e['cores']} cores: {e['wall_s']:,.0f} s wall, "
          f"{e['core_hours']:,.1f} core-hours, {e['merged_bytes'] / 1e9:,.1f} GB merged")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

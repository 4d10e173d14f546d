"""Engine-core speed: a batch of 1,500 varied operating points through the full model (equilibrium, NO, CO).

Prints the figures; with ``--json`` the last line is a JSON object with ``us_per_point`` (median wall
microseconds per operating point on one core), ``us_per_point_2_threads`` and ``compile_s``, and
``diesel_us_per_point`` (the same for 1,500 varied points of the compression-ignition preset: double Wiebe,
diffusion-flame NO elements, soot).
Target (issue 2): at most 500 us per point on one core (the paper's simulator: ~0.5 s per point).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

COLD_COMPILE = """
import time
t0 = time.perf_counter()
from pmodes.engine import simulate
simulate([2000.0, 3000.0], 2.0e-4, [1.3e-5, 1.2e-5])
print(time.perf_counter() - t0)
"""


def cold_compile_s() -> float:
    """Import + first call in a fresh process with an empty numba cache (what a new worker pays)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, "-c", COLD_COMPILE], env=env, capture_output=True, text=True,
                             check=True, timeout=900)
    return float(out.stdout.strip().splitlines()[-1])


def varied_points(n: int, seed: int):
    import numpy as np

    from pmodes.engine import SI_2L_4CYL_PFI, air_mass_for_inlet_pressure
    from pmodes.thermo import ISO_OCTANE

    rng = np.random.default_rng(seed)
    p_in = rng.uniform(25e3, 100e3, n)
    t_in = rng.uniform(263.0, 318.0, n)
    air = air_mass_for_inlet_pressure(SI_2L_4CYL_PFI, p_in, t_in)
    phi = rng.uniform(0.8, 1.2, n)
    return dict(
        rpm=rng.uniform(800.0, 6000.0, n),
        air_mass_kg=air,
        fuel_mass_kg=phi * air / ISO_OCTANE.stoichiometric_afr(),
        inlet_pressure_pa=p_in,
        inlet_temperature_k=t_in,
        spark_advance_deg_btdc=rng.uniform(5.0, 40.0, n),
        internal_egr_fraction=rng.uniform(0.0, 0.2, n),
        specific_humidity_kg_per_kg=rng.uniform(0.0, 0.015, n),
        compression_ratio=rng.uniform(8.5, 12.5, n),
    )


def varied_diesel_points(n: int, seed: int):
    """Varied operating points of the diesel preset (idle to full load, boost, timing, compression ratio)."""
    import numpy as np

    from pmodes.engine import CI_2L_4CYL_CR, air_mass_for_inlet_pressure
    from pmodes.thermo import N_DODECANE

    rng = np.random.default_rng(seed)
    p_in = rng.uniform(98e3, 240e3, n)
    t_in = rng.uniform(290.0, 330.0, n)
    air = air_mass_for_inlet_pressure(CI_2L_4CYL_CR, p_in, t_in)
    phi = rng.uniform(0.1, 0.75, n)
    return dict(
        rpm=rng.uniform(800.0, 4200.0, n),
        air_mass_kg=air,
        fuel_mass_kg=phi * air / N_DODECANE.stoichiometric_afr(),
        inlet_pressure_pa=p_in,
        inlet_temperature_k=t_in,
        injection_timing_deg_btdc=rng.uniform(-4.0, 16.0, n),
        internal_egr_fraction=rng.uniform(0.0, 0.1, n),
        specific_humidity_kg_per_kg=rng.uniform(0.0, 0.015, n),
        compression_ratio=rng.uniform(14.5, 18.5, n),
        engine=CI_2L_4CYL_CR,
        fuel=N_DODECANE,
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1500)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--skip-compile", action="store_true", help="do not measure the cold compile")
    args = parser.parse_args(argv)

    t0 = time.perf_counter()
    import numba
    import numpy as np

    from pmodes.engine import simulate

    import_s = time.perf_counter() - t0
    points = varied_points(args.points, args.seed)
    tiny = {k: v[:2] for k, v in points.items()}
    t0 = time.perf_counter()
    simulate(**tiny)
    cached_first_call_s = time.perf_counter() - t0
    compile_s = cold_compile_s() if not args.skip_compile else float("nan")

    def timed(threads: int, fuelled: bool = True) -> list[float]:
        numba.set_num_threads(threads)
        kwargs = dict(points)
        if not fuelled:
            kwargs["fuel_mass_kg"] = np.zeros(args.points)
        runs = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            result = simulate(**kwargs)
            runs.append((time.perf_counter() - t) / args.points * 1e6)
        assert not result["failed"].any()
        return runs, result

    one, result = timed(1)
    two, _ = timed(min(2, numba.config.NUMBA_NUM_THREADS))
    motored, _ = timed(1, fuelled=False)
    numba.set_num_threads(1)
    diesel = varied_diesel_points(args.points, args.seed)
    simulate(**{k: (v[:2] if hasattr(v, "shape") else v) for k, v in diesel.items()})
    diesel_runs = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        diesel_result = simulate(**diesel)
        diesel_runs.append((time.perf_counter() - t) / args.points * 1e6)
    assert not diesel_result["failed"].any()
    figures = {
        "points": args.points,
        "repeats": args.repeats,
        "us_per_point": statistics.median(one),
        "us_per_point_2_threads": statistics.median(two),
        "us_per_point_motored": statistics.median(motored),
        "speedup_2_threads": statistics.median(one) / statistics.median(two),
        "compile_s": compile_s,
        "cached_first_call_s": cached_first_call_s,
        "import_s": import_s,
        "mean_equilibrium_iterations_per_point": float(np.mean(result["equilibrium_iterations"])),
        "diesel_us_per_point": statistics.median(diesel_runs),
        "diesel_mean_equilibrium_iterations_per_point": float(np.mean(diesel_result["equilibrium_iterations"])),
        "load_average_1min": os.getloadavg()[0],
    }
    print(f"engine_cycle: {args.points} varied points, median of {args.repeats} runs")
    for key, value in figures.items():
        print(f"  {key:40s} {value:.4g}" if isinstance(value, float) else f"  {key:40s} {value}")
    print(f"  paper pMODES ~0.5 s per point -> speed-up {0.5e6 / figures['us_per_point']:.0f}x on one core")
    if args.json:
        print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

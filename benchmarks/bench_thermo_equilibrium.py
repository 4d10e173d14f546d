"""Speed of the equilibrium kernels (not a test): warm tracking along a cycle-like T, p path and cold solves.

Run: ``PYTHONPATH=src python benchmarks/bench_thermo_equilibrium.py``. Calls are made from inside a compiled
loop, as the engine cycle makes them, so Python call overhead is excluded.
"""

import time

import numpy as np

from pmodes.jit import njit
from pmodes.thermo.equilibrium import equilibrium_kernel, equilibrium_track
from pmodes.thermo.flame import fuel_element_vector, reactant_moles
from pmodes.thermo.fuel import ISO_OCTANE
from pmodes.thermo.species import ELEMENT_MATRIX, species_table


@njit
def _track_loop(table, T, p, b, n_iter):
    state = np.full(6, np.nan)
    x = np.zeros(12)
    total = 0
    for k in range(T.shape[0]):
        total += equilibrium_track(table, T[k], p[k], b, state, x, n_iter)
    return total


@njit
def _cold_loop(table, T, p, b):
    state = np.full(6, np.nan)
    x = np.zeros(12)
    total = 0
    for k in range(T.shape[0]):
        state[5] = np.nan
        total += equilibrium_kernel(table, T[k], p[k], b, state, x)
    return total


def main(n=1000, repeats=5):
    table = species_table(None)
    r = reactant_moles(ISO_OCTANE, 1.0)
    b = r[:12] @ ELEMENT_MATRIX + r[12] * fuel_element_vector(ISO_OCTANE)
    theta = np.linspace(0.0, np.pi, n)
    T = 1800.0 + 800.0 * np.sin(theta)  # 1800 -> 2600 -> 1800 K, ~1.6 K per call
    p = (5.0 + 50.0 * np.sin(theta)) * 1e5
    _track_loop(table, T[:3], p[:3], b, 2)
    _cold_loop(table, T[:3], p[:3], b)
    for name, run in (("track n_iter=2", lambda: _track_loop(table, T, p, b, 2)),
                      ("track n_iter=1", lambda: _track_loop(table, T, p, b, 1)),
                      ("cold solve", lambda: _cold_loop(table, T, p, b))):
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            iters = run()
            best = min(best, time.perf_counter() - t0)
        print(f"{name:15s}: {best / n * 1e6:6.2f} us/call, {iters / n:5.2f} Newton iterations/call")


if __name__ == "__main__":
    main()

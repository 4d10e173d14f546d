"""Synthetic stand-in for the simulator data: a smooth, nonlinear, strictly positive map from 10 to 5.

Until the pMODES datasets exist (``train-data-1`` etc.), tests and benchmarks use this generator. It has
the study's shape (10 inputs, 5 positive outputs) and mimics its character only loosely:

* inputs are drawn uniformly in [0, 1]^10 and mapped to ranges resembling the paper's 10 inputs (ambient
  temperature [K], humidity [-], valve timing/internal EGR [-], compression ratio [-], spark timing
  [deg BTDC], gear ratio [-], fuel injection rate [g/s], air-fuel ratio [-], inlet pressure [bar], intake
  air mass [g/s]);
* outputs are smooth functions (products, exponentials, a sine) of the unit-cube inputs, scaled to
  ranges like exhaust temperature [K], exhaust pressure [bar], NO [ppm], CO [ppm] and brake torque [N m],
  all strictly positive so that MAPE is defined.

It is not physics: it exists to exercise the code paths and to time training on data of the right size.
"""

from __future__ import annotations

import numpy as np

__all__ = ["INPUT_NAMES", "OUTPUT_NAMES", "make_engine_like"]

INPUT_NAMES = (
    "ambient_temperature_k", "air_humidity", "internal_egr_fraction", "compression_ratio",
    "spark_timing_deg_btdc", "gear_ratio", "fuel_flow_g_per_s", "air_fuel_ratio",
    "inlet_pressure_bar", "intake_air_g_per_s",
)
OUTPUT_NAMES = ("exhaust_temperature_k", "exhaust_pressure_bar", "no_ppm", "co_ppm", "torque_nm")

_LO = np.array([260.0, 0.0, 0.0, 8.0, 5.0, 0.6, 0.1, 12.0, 0.3, 1.0])
_HI = np.array([320.0, 0.03, 0.2, 12.0, 40.0, 3.5, 5.0, 17.0, 1.0, 80.0])


def make_engine_like(n_samples: int, random_state=None):
    """Return ``(X, y)``: X of shape (n_samples, 10) in physical-like units, y of shape (n_samples, 5) > 0."""
    rng = np.random.default_rng(random_state)
    u = rng.random((n_samples, 10))
    X = _LO + u * (_HI - _LO)
    load = 0.6 * u[:, 6] + 0.4 * u[:, 9]
    y = np.empty((n_samples, 5))
    y[:, 0] = 600.0 + 500.0 * load + 80.0 * np.sin(np.pi * u[:, 4]) - 60.0 * u[:, 2] + 30.0 * u[:, 0]
    y[:, 1] = 1.0 + 0.8 * u[:, 8] * (0.5 + load) + 0.1 * u[:, 5]
    y[:, 2] = 50.0 + 3000.0 * np.exp(1.5 * load + 0.8 * u[:, 4] - 1.2 * u[:, 2] - 0.6 * u[:, 1]) / np.exp(2.3)
    y[:, 3] = 200.0 + 4000.0 * np.exp(-3.0 * (u[:, 7] - 0.2) ** 2) * (0.5 + 0.5 * u[:, 3])
    y[:, 4] = 10.0 + 180.0 * load * (0.8 + 0.2 * np.cos(np.pi * (u[:, 4] - 0.4))) + 15.0 * u[:, 3]
    return X, y

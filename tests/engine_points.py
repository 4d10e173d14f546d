"""Shared helpers for the engine tests: operating points of the default 2 L engine by load and phi."""

import contextlib
import sys

import numpy as np
from numba.core.registry import CPUDispatcher

from pmodes.engine import SI_2L_4CYL_PFI, air_mass_for_inlet_pressure, simulate
from pmodes.thermo import ISO_OCTANE

AFR_STOICH = ISO_OCTANE.stoichiometric_afr()


def run(inlet_pressure_pa=50e3, phi=1.0, rpm=2000.0, **kwargs):
    """Simulate at the given manifold pressure(s) and equivalence ratio(s) (air mass from 90 % eta_v)."""
    air = air_mass_for_inlet_pressure(SI_2L_4CYL_PFI, inlet_pressure_pa, kwargs.get("inlet_temperature_k", 298.15))
    fuel = np.asarray(phi) * air / AFR_STOICH
    return simulate(rpm, air, fuel, inlet_pressure_pa=inlet_pressure_pa, **kwargs)


def mbt(inlet_pressure_pa=50e3, phi=1.0, rpm=2000.0, spark=np.arange(0.0, 50.0, 1.0), **kwargs):
    """Return (outputs at the maximum-brake-torque spark, the full spark sweep, the spark grid)."""
    sweep = run(inlet_pressure_pa, phi, rpm, spark_advance_deg_btdc=spark, **kwargs)
    i = int(np.argmax(sweep["brake_torque_nm"]))
    return {k: v[i] for k, v in sweep.items()}, sweep, spark


@contextlib.contextmanager
def engine_kernels_as_python():
    """Inside the block every compiled function of pmodes.engine (its stages and their helpers) is its plain
    Python ``py_func`` wherever pmodes.engine refers to it; pmodes.thermo (equilibrium) stays compiled."""
    swapped = []
    for name, module in list(sys.modules.items()):
        if not name.startswith("pmodes.engine.") or module is None:
            continue
        for attribute, value in vars(module).items():
            if isinstance(value, CPUDispatcher) and value.py_func.__module__.startswith("pmodes.engine."):
                swapped.append((module, attribute, value))
    for module, attribute, value in swapped:
        setattr(module, attribute, value.py_func)
    try:
        yield
    finally:
        for module, attribute, value in swapped:
            setattr(module, attribute, value)


def compiled_and_reference(inputs_row, engine, fuel, step_deg, n_slices):
    """Outputs of the compiled kernel and of its plain-Python ``py_func`` (with every engine stage in plain
    Python too, :func:`engine_kernels_as_python`) for one operating point."""
    from pmodes.engine import api, cycle

    params = api.engine_parameters(engine, fuel, step_deg=step_deg, n_slices=n_slices)
    table = api.fuel_table(fuel)
    compiled = np.empty(cycle.N_OUTPUTS)
    reference = np.empty(cycle.N_OUTPUTS)
    no_trace = np.zeros((0, cycle.N_TRACE))
    cycle.simulate_point(inputs_row, params, table, compiled, no_trace)
    python_kernel = cycle.simulate_point.py_func
    with engine_kernels_as_python():
        python_kernel(inputs_row, params, table, reference, no_trace)
    return compiled, reference

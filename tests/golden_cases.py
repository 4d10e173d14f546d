"""The cases behind the golden outputs (tests/golden/): what is simulated, how, and how closely it must match.

Each case is a function ``run_<name>(inputs) -> {column: ndarray}`` that replays stored inputs through a
public entry point of pMODES, plus ``inputs_<name>()`` that draws those inputs once (seeded Latin hypercube,
scipy.stats.qmc) when the golden outputs are made. The tests read the inputs back from the golden file, so
the sampling itself is never part of the comparison.

``TOLERANCE`` is the relative tolerance of each case: 0 means bitwise (``np.array_equal``, NaN equal to NaN).
Every case is bitwise today; a case whose floating-point summation order has to change says so here, with
its reason, and may use at most 1e-12.

Regenerate on purpose, when physics changes: ``make golden`` (``tools/make_golden.py``); name the change in
the commit. The tests never write these files.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from scipy.stats import qmc

GOLDEN_DIR = Path(__file__).resolve().parent / "golden"
SEED = 20261215

#: name -> relative tolerance (0: bitwise)
TOLERANCE = {
    "engine_si": 0.0,
    "engine_ci": 0.0,
    "trace_si": 0.0,
    "trace_ci": 0.0,
    "drive_si": 0.0,
    "drive_ci": 0.0,
    "campaign": 0.0,
}

# (name, low, high) of the sampled engine inputs; air and fuel follow from inlet pressure and phi.
_SI_RANGES = (
    ("rpm", 700.0, 6200.0),
    ("inlet_pressure_pa", 25.0e3, 100.0e3),
    ("phi", 0.75, 1.25),
    ("spark_advance_deg_btdc", 2.0, 45.0),
    ("specific_humidity_kg_per_kg", 0.0, 0.025),
    ("internal_egr_fraction", 0.0, 0.25),
    ("inlet_temperature_k", 255.0, 330.0),
    ("compression_ratio", 8.5, 13.5),
    ("wall_temperature_k", 360.0, 470.0),
    ("residual_temperature_k", 600.0, 1300.0),
    ("ambient_pressure_pa", 80.0e3, 103.0e3),
)
_CI_RANGES = (
    ("rpm", 800.0, 4500.0),
    ("inlet_pressure_pa", 95.0e3, 250.0e3),
    ("phi", 0.1, 0.75),
    ("injection_timing_deg_btdc", -4.0, 20.0),
    ("specific_humidity_kg_per_kg", 0.0, 0.02),
    ("internal_egr_fraction", 0.0, 0.25),
    ("inlet_temperature_k", 280.0, 340.0),
    ("compression_ratio", 15.0, 18.5),
    ("wall_temperature_k", 380.0, 480.0),
    ("residual_temperature_k", 500.0, 1000.0),
    ("ambient_pressure_pa", 85.0e3, 103.0e3),
)


def _latin_hypercube(ranges, n, seed):
    unit = qmc.LatinHypercube(d=len(ranges), seed=seed).random(n)
    low = np.array([r[1] for r in ranges])
    high = np.array([r[2] for r in ranges])
    return {name: column for (name, *_), column in zip(ranges, (low + unit * (high - low)).T)}


def _engine(combustion):
    from pmodes.engine import CI_2L_4CYL_CR, SI_2L_4CYL_PFI
    from pmodes.thermo import ISO_OCTANE, N_DODECANE

    return (CI_2L_4CYL_CR, N_DODECANE) if combustion == "ci" else (SI_2L_4CYL_PFI, ISO_OCTANE)


def _engine_kwargs(inputs, combustion):
    from pmodes.engine import air_mass_for_inlet_pressure

    engine, fuel = _engine(combustion)
    kwargs = {k: np.asarray(v, dtype=float) for k, v in inputs.items() if k != "phi"}
    air = air_mass_for_inlet_pressure(engine, kwargs["inlet_pressure_pa"], kwargs["inlet_temperature_k"])
    fuel_mass = np.asarray(inputs["phi"], dtype=float) * air / fuel.stoichiometric_afr()
    return air, fuel_mass, kwargs, engine, fuel


def inputs_engine_si():
    inputs = _latin_hypercube(_SI_RANGES, 200, SEED)
    inputs["phi"][:4] = 0.0  # four motored points (fuel 0)
    return inputs


def inputs_engine_ci():
    return _latin_hypercube(_CI_RANGES, 100, SEED + 1)


def _run_engine(inputs, combustion):
    from pmodes.engine import simulate

    air, fuel_mass, kwargs, engine, fuel = _engine_kwargs(inputs, combustion)
    rpm = kwargs.pop("rpm")
    out = simulate(rpm, air, fuel_mass, engine=engine, fuel=fuel, raise_on_failure=False, **kwargs)
    return {k: np.asarray(v, dtype=float) for k, v in out.items()}


def run_engine_si(inputs):
    return _run_engine(inputs, "si")


def run_engine_ci(inputs):
    return _run_engine(inputs, "ci")


def _one_point(inputs, index):
    return {k: np.asarray(v)[index:index + 1] for k, v in inputs.items()}


def _run_trace(inputs, combustion):
    from pmodes.engine import simulate_trace

    air, fuel_mass, kwargs, engine, fuel = _engine_kwargs(inputs, combustion)
    outputs, trace = simulate_trace(air_mass_kg=air, fuel_mass_kg=fuel_mass, engine=engine, fuel=fuel, **kwargs)
    columns = {f"trace_{k}": np.asarray(v, dtype=float) for k, v in trace.items()}
    columns.update({k: np.array([v], dtype=float) for k, v in outputs.items()})
    return columns


def inputs_trace_si():
    return _one_point(inputs_engine_si(), 10)


def inputs_trace_ci():
    return _one_point(inputs_engine_ci(), 10)


def run_trace_si(inputs):
    return _run_trace(inputs, "si")


def run_trace_ci(inputs):
    return _run_trace(inputs, "ci")


# ------------------------------------------------------------------------------------------------ drive
_DRIVE = {
    "si": dict(commute="suburban_1", seconds=300,
               settings=dict(spark_offset_deg=-3.0, gear_ratio_scale=1.1, ambient_temperature_k=305.0,
                             relative_humidity=0.7, internal_egr_fraction=0.12, compression_ratio=11.0)),
    "ci": dict(commute="urban_2", seconds=300,
               settings=dict(injection_offset_deg=2.0, gear_ratio_scale=0.9, ambient_temperature_k=280.0,
                             relative_humidity=0.3, internal_egr_fraction=0.08)),
}


def _drive_inputs(combustion):
    spec = _DRIVE[combustion]
    inputs = {"commute": np.array(spec["commute"]), "seconds": np.array(spec["seconds"])}
    inputs.update({k: np.array(float(v)) for k, v in spec["settings"].items()})
    return inputs


def _run_drive(inputs, combustion):
    from pmodes.campaign.cases import commute_cycle
    from pmodes.drive import DriveSettings, default_vehicle, simulate

    values = {k: v for k, v in inputs.items()}
    cycle = commute_cycle(str(values.pop("commute")), int(values.pop("seconds")))
    settings = DriveSettings(**{k: float(v) for k, v in values.items()})
    result = simulate(cycle, default_vehicle("diesel" if combustion == "ci" else "gasoline"), settings)
    columns = {k: np.asarray(v, dtype=float) for k, v in result.series.items()}
    columns.update({f"total_{k}": np.array([v], dtype=float) for k, v in result.totals.items()})
    return columns


def inputs_drive_si():
    return _drive_inputs("si")


def inputs_drive_ci():
    return _drive_inputs("ci")


def run_drive_si(inputs):
    return _run_drive(inputs, "si")


def run_drive_ci(inputs):
    return _run_drive(inputs, "ci")


# --------------------------------------------------------------------------------------------- campaign
def inputs_campaign():
    return {"dataset": np.array("train-data-1"), "limit": np.array(2), "duration_s": np.array(60)}


def run_campaign(inputs):
    """``python -m pmodes campaign --dataset train-data-1 --limit 2 --duration-s 60`` (serial executor)."""
    from pmodes.campaign import CaseOptions, build_dataset
    from pmodes.campaign.store import read_dataset

    with tempfile.TemporaryDirectory() as out_dir:
        path = build_dataset(str(inputs["dataset"]), out_dir, executor="serial", limit=int(inputs["limit"]),
                             quiet=True, options=CaseOptions(duration_s=int(inputs["duration_s"])))
        columns, attrs = read_dataset(path)
    result = {f"points_{k}": np.asarray(v, dtype=float) for k, v in columns.items()}
    for name, values in attrs["cases"].items():
        if np.asarray(values).dtype.kind in "biuf":
            result[f"cases_{name}"] = np.asarray(values, dtype=float)
    return result


CASES = tuple(TOLERANCE)


def inputs_of(name):
    return globals()[f"inputs_{name}"]()


def run(name, inputs):
    return globals()[f"run_{name}"](inputs)


def golden_path(name) -> Path:
    return GOLDEN_DIR / f"{name}.npz"


def save(name, inputs, outputs) -> Path:
    path = golden_path(name)
    arrays = {f"in__{k}": np.asarray(v) for k, v in inputs.items()}
    arrays.update({f"out__{k}": np.asarray(v) for k, v in outputs.items()})
    np.savez_compressed(path, **arrays)
    return path


def load(name):
    with np.load(golden_path(name), allow_pickle=False) as data:
        inputs = {k[4:]: data[k] for k in data.files if k.startswith("in__")}
        outputs = {k[5:]: data[k] for k in data.files if k.startswith("out__")}
    return inputs, outputs


def mismatches(expected, actual, tolerance):
    """Human-readable differences between two {column: array} dicts (empty when they match)."""
    problems = []
    if set(expected) != set(actual):
        problems.append(f"columns differ: missing {sorted(set(expected) - set(actual))}, "
                        f"extra {sorted(set(actual) - set(expected))}")
    for name in sorted(set(expected) & set(actual)):
        a, b = np.asarray(expected[name], dtype=float), np.asarray(actual[name], dtype=float)
        if a.shape != b.shape:
            problems.append(f"{name}: shape {b.shape}, golden {a.shape}")
            continue
        if tolerance == 0.0:
            same = np.array_equal(a, b, equal_nan=True)
        else:
            same = np.allclose(b, a, rtol=tolerance, atol=0.0, equal_nan=True)
        if not same:
            with np.errstate(invalid="ignore", divide="ignore"):
                rel = np.abs(b - a) / np.maximum(np.abs(a), 1e-300)
            rel = np.where(np.isnan(a) & np.isnan(b), 0.0, rel)
            worst = int(np.nanargmax(np.where(np.isfinite(rel), rel, np.inf))) if rel.size else 0
            problems.append(f"{name}: {int(np.sum(~(np.isclose(b, a, rtol=tolerance, atol=0, equal_nan=True))))} "
                            f"of {a.size} values differ; worst row {worst}: {b.flat[worst]!r} vs golden "
                            f"{a.flat[worst]!r} (relative {rel.flat[worst]:.3g})")
    return problems

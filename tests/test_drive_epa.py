"""Fuel economy against EPA measurements on a small, evenly spread sample (the full run: tools/...report.py)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

REPORT = Path(__file__).resolve().parents[1] / "tools" / "epa_fuel_economy_report.py"


def load_report():
    spec = importlib.util.spec_from_file_location("epa_fuel_economy_report", REPORT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_epa_sample_fuel_economy_errors_are_within_the_bounds():
    report = load_report()
    rows, summary = report.evaluate(limit=3)
    assert len(rows) == 3
    errors = np.array([r[f"{c}_error"] for r in rows for c, _ in report.CYCLES if f"{c}_error" in r])
    assert errors.size >= 5
    assert np.median(np.abs(errors)) <= report.MEDIAN_BOUND
    assert np.percentile(np.abs(errors), 90) <= report.P90_BOUND

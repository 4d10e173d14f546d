"""Importing pmodes and surrogate loads neither hydra nor mlflow (docs/design.md §2); experiments does."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
BANNED = ("hydra", "omegaconf", "mlflow")

CHECK = r"""
import json, sys
import pmodes, pmodes.campaign, pmodes.engine, pmodes.thermo, pmodes.vehicle
import surrogate, surrogate.metrics, surrogate.timing, surrogate.models.classical
print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] in %r)))
""" % (BANNED,)


def _loaded(script):
    out = subprocess.run([sys.executable, "-c", script], env={"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"},
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_pmodes_and_surrogate_load_neither_hydra_nor_mlflow():
    assert _loaded(CHECK) == []


def test_the_check_sees_hydra_and_mlflow_when_they_are_imported():
    loaded = _loaded(CHECK.replace("import pmodes,", "import experiments.run, experiments.tracking, mlflow, pmodes,"))
    assert {m.split(".")[0] for m in loaded} == set(BANNED)

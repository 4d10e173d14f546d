"""`surrogate` never imports hydra or mlflow (docs/design.md §2), even when both are installed.

The check runs in a fresh interpreter whose path holds stand-in ``hydra``, ``omegaconf`` and ``mlflow``
packages that record being imported, so it fails whether or not the real ones are installed. It imports
every surrogate module and trains and predicts with the DNN and a classical model (Lightning imports
lazily during ``Trainer.fit``).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

SCRIPT = r"""
import json, sys
import numpy as np
import surrogate
from surrogate import metrics, scaling, timing, synthetic, validation, registry
from surrogate.models import backprop, batches, classical, dnn, lightning_module, network
X, y = synthetic.make_engine_like(64, 0)
for name in ("dnn", "lm", "xgb", "lgbm"):
    kw = {"epochs": 1} if name == "dnn" else {"n_jobs": 1}
    surrogate.make_model(name, **kw).fit(X, y).predict(X)
"""

REPORT = r"""
import json, sys
banned = ("hydra", "omegaconf", "mlflow")
print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] in banned)))
"""


def _run(tmp_path, script):
    for pkg in ("hydra", "omegaconf", "mlflow"):
        d = tmp_path / pkg
        d.mkdir(exist_ok=True)
        (d / "__init__.py").write_text(f"__version__ = '0.0.0'\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), str(SRC), env.get("PYTHONPATH", "")])
    out = subprocess.run([sys.executable, "-c", script + REPORT], env=env, capture_output=True,
                         text=True, timeout=120, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_surrogate_does_not_import_hydra_or_mlflow(tmp_path):
    assert _run(tmp_path, SCRIPT) == []


def test_the_check_detects_an_import(tmp_path):
    # Proves the stand-ins are found: a stray `import mlflow` would be reported.
    assert _run(tmp_path, "import surrogate\nimport mlflow\n") == ["mlflow"]

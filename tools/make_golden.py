"""Regenerate the golden outputs of pMODES (tests/golden/*.npz and MANIFEST.json): ``make golden``.

Run this on purpose, when a physics change is meant to move the numbers, and name the change in the commit
(the way Cantera keeps its reference outputs); the tests only ever read these files. The cases, their
inputs and their tolerances are defined in ``tests/golden_cases.py``.

    python tools/make_golden.py              # every case
    python tools/make_golden.py engine_si    # some cases
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import golden_cases  # noqa: E402


def _git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", metavar="CASE",
                        help="cases to regenerate (default: all)")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.cases) - set(golden_cases.CASES))
    if unknown:
        parser.error(f"unknown case(s) {unknown}: expected some of {list(golden_cases.CASES)}")
    from pmodes.provenance import physics_digest

    golden_cases.GOLDEN_DIR.mkdir(exist_ok=True)
    manifest_path = golden_cases.GOLDEN_DIR / "MANIFEST.json"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else {"cases": {}}
    for name in args.cases or golden_cases.CASES:
        start = time.perf_counter()
        inputs = golden_cases.inputs_of(name)
        outputs = golden_cases.run(name, inputs)
        path = golden_cases.save(name, inputs, outputs)
        rows = max(v.size for v in outputs.values())
        manifest["cases"][name] = {"columns": len(outputs), "rows": int(rows),
                                   "tolerance": golden_cases.TOLERANCE[name]}
        print(f"{name:10s} {len(outputs):4d} columns, {rows:5d} rows -> {path.relative_to(ROOT)} "
              f"({time.perf_counter() - start:.1f} s)")
    manifest.update(physics_digest=physics_digest(), made_from_commit=_git_commit(),
                    python=platform.python_version(), machine=platform.machine())
    import numba
    import numpy

    manifest.update(numpy=numpy.__version__, numba=numba.__version__)
    manifest_path.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Numba's on-disk cache under several processes at once (numba #10128)."""

import json
import os
import subprocess
import sys

PROGRAM = """
import json, numpy as np
from pmodes.engine import simulate
r = simulate(np.array([1500.0, 3000.0]), 2.0e-4, np.array([1.3e-5, 0.0]), inlet_pressure_pa=45e3)
print(json.dumps({k: [float(x) for x in v] for k, v in r.items() if k != "failed"}))
"""


def run_concurrently(n, env):
    procs = [subprocess.Popen([sys.executable, "-c", PROGRAM], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, env=env) for _ in range(n)]
    outs = []
    for p in procs:
        stdout, stderr = p.communicate(timeout=600)
        assert p.returncode == 0, stderr
        outs.append(json.loads(stdout.strip().splitlines()[-1]))
    return outs


def test_two_processes_filling_one_empty_cache_then_a_reader_agree(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))
    writers = run_concurrently(2, env)
    assert any((tmp_path / "numba-cache").rglob("*.nbi")), "no cache index written"
    reader = run_concurrently(1, env)[0]
    for out in writers:
        assert out == reader

"""Executors and processes: bitwise-identical data from serial, processes and MPI; resume after SIGKILL; CLI.

Subprocess runs reach the stand-in simulator through the documented ``--simulator module:function`` option
and ``PYTHONPATH`` (src and tests); every subprocess has a timeout.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from campaign_standin import driveline_standin, engine_standin

from pmodes.campaign import build_dataset, read_dataset
from pmodes.campaign.store import parts_dir

TESTS = Path(__file__).resolve().parent
SRC = TESTS.parent / "src"
STANDIN = "campaign_standin:driveline_standin"


def _env(**extra):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), str(TESTS), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env.update(extra)
    return env


def _cli(*args, timeout=120, **env):
    return subprocess.run([sys.executable, "-m", "pmodes", "campaign", *args], env=_env(**env), capture_output=True,
                          text=True, timeout=timeout)


def _mpiexec():
    found = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which("mpiexec")
    if found is None:
        pytest.skip("mpiexec not found")
    return found


def assert_same_dataset(a: Path, b: Path):
    ca, aa = read_dataset(a)
    cb, ab = read_dataset(b)
    assert list(ca) == list(cb)
    for name in ca:
        assert ca[name].dtype == cb[name].dtype and ca[name].tobytes() == cb[name].tobytes(), name
    for key in set(aa) | set(ab):
        if key == "cases":
            for field in aa[key]:
                np.testing.assert_array_equal(aa[key][field], ab[key][field])
        else:
            assert aa[key] == ab[key], key
    assert a.read_bytes() == b.read_bytes()  # no timestamps: the merged files are identical byte for byte


@pytest.fixture(scope="module")
def serial_train8(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    return build_dataset("train-data-1", out, executor="serial", limit=8, quiet=True, simulate_fn=driveline_standin)


def test_process_executor_matches_serial_bitwise_and_warms_each_worker_once(serial_train8, tmp_path, monkeypatch):
    log = tmp_path / "warm.log"
    monkeypatch.setenv("PMODES_STANDIN_WARM_LOG", str(log))
    path = build_dataset("train-data-1", tmp_path / "out", executor="process", workers=2, limit=8, quiet=True,
                         simulate_fn=driveline_standin)
    assert_same_dataset(serial_train8, path)
    warm_pids = log.read_text().split()
    assert len(warm_pids) == len(set(warm_pids)) == 2  # one warm-up per worker, before its cases


@pytest.mark.mpi
def test_mpi_executor_end_to_end_matches_serial_bitwise(serial_train8, tmp_path):
    mpiexec = _mpiexec()
    cmd = [mpiexec, "-n", "2", sys.executable, "-m", "mpi4py.futures", "-m", "pmodes", "campaign",
           "--dataset", "train-data-1", "--limit", "8", "--out", str(tmp_path), "--executor", "mpi", "--quiet",
           "--simulator", STANDIN]
    run = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert Path(run.stdout.strip()) == tmp_path / "train-data-1.h5"
    assert_same_dataset(serial_train8, tmp_path / "train-data-1.h5")


def test_resume_after_sigkill_recomputes_only_missing_cases_and_matches_an_uninterrupted_run(tmp_path):
    reference = build_dataset("train-data-1", tmp_path / "ref", executor="serial", limit=16, quiet=True,
                              simulate_fn=driveline_standin)
    out = tmp_path / "killed"
    args = [sys.executable, "-m", "pmodes", "campaign", "--dataset", "train-data-1", "--limit", "16", "--out",
            str(out), "--executor", "process", "--workers", "2", "--quiet", "--simulator", STANDIN]
    victim = subprocess.Popen(args, env=_env(PMODES_STANDIN_SLEEP_S="0.4"), stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    parts = parts_dir(out, "train-data-1")
    deadline = time.monotonic() + 90
    try:
        while len(list(parts.glob("c*/*.h5"))) < 3:
            assert victim.poll() is None, "the campaign finished before it could be killed"
            assert time.monotonic() < deadline, "no shards appeared"
            time.sleep(0.05)
    finally:
        os.killpg(victim.pid, signal.SIGKILL)  # the parent and its workers, as a node failure would
        victim.wait(timeout=30)
    assert victim.returncode == -signal.SIGKILL
    assert not (out / "train-data-1.h5").exists()
    survivors = {p: p.stat().st_mtime_ns for p in parts.glob("c*/*.h5")}
    assert 3 <= len(survivors) < 16
    rerun = _cli("--dataset", "train-data-1", "--limit", "16", "--out", str(out), "--executor", "process",
                 "--workers", "2", "--quiet", "--simulator", STANDIN)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{len(survivors)} already done, {16 - len(survivors)} to simulate" in rerun.stderr
    assert all(p.stat().st_mtime_ns == t for p, t in survivors.items())  # finished cases were not recomputed
    assert not list(parts.glob("**/.*.tmp-*"))
    assert_same_dataset(reference, out / "train-data-1.h5")


def test_cli_rejects_bad_input_before_any_work(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    unknown = _cli("--dataset", "train-data-3", "--out", str(tmp_path), "--simulator", STANDIN)
    assert unknown.returncode == 2 and "unknown dataset 'train-data-3'" in unknown.stderr
    unwritable = _cli("--dataset", "test-data-1a", "--out", str(blocker / "x"), "--simulator", STANDIN)
    assert unwritable.returncode == 2 and "not writable" in unwritable.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[levels]\nambient_temperature_k = [150.0, 298.15]\n")
    levels = _cli("--dataset", "test-data-1a", "--out", str(tmp_path), "--config", str(bad), "--simulator", STANDIN)
    assert levels.returncode == 2 and "outside the physical range" in levels.stderr
    assert not list(tmp_path.glob("*.parts"))


def test_cli_estimate_prints_time_and_disk_of_the_full_campaign():
    run = _cli("--estimate", "--cores", "64", "--limit", "2", "--json", "--simulator", STANDIN)
    assert run.returncode == 0, run.stderr
    import json

    result = json.loads(run.stdout)
    assert result["full_cases"] == 250_000 and result["full_points"] == 375_000_000 and result["cores"] == 64
    assert result["wall_s"] > 0 and result["merged_bytes"] > 0


@pytest.mark.slow
@pytest.mark.mpi
def test_engine_standin_is_bitwise_identical_across_serial_processes_and_mpi(tmp_path):
    """The numba engine kernel (parallel batch) gives the same bits in every executor (~1-2 min)."""
    mpiexec = _mpiexec()
    serial = build_dataset("test-data-1b", tmp_path / "s", executor="serial", limit=2, quiet=True,
                           simulate_fn=engine_standin)
    procs = build_dataset("test-data-1b", tmp_path / "p", executor="process", workers=2, limit=2, quiet=True,
                          simulate_fn=engine_standin)
    cmd = [mpiexec, "-n", "2", sys.executable, "-m", "mpi4py.futures", "-m", "pmodes", "campaign", "--dataset",
           "test-data-1b", "--limit", "2", "--out", str(tmp_path / "m"), "--executor", "mpi", "--quiet",
           "--simulator", "campaign_standin:engine_standin"]
    run = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert_same_dataset(serial, procs)
    assert_same_dataset(serial, tmp_path / "m" / "test-data-1b.h5")

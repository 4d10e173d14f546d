"""HDF5 store of a campaign: one shard per finished case, merged into one self-describing file per dataset.

Layout on disk (``DIR`` is ``--out``, ``NAME`` the dataset)::

    DIR/NAME.h5                       the merged dataset (written last, atomically)
    DIR/NAME.parts/manifest.json      fingerprint of what the shards hold (config, options, simulator)
    DIR/NAME.parts/cNN/IIIIII.h5      one finished case (commute index NN, case id IIIIII)
    DIR/NAME.parts/failed/IIIIII.json one failed case: error type, message, traceback

A shard is written by the worker that computed the case, to a temporary name in the same directory, then
renamed (``os.replace``, atomic on POSIX), so a shard either exists complete or not at all; a kill leaves at
most stray ``*.tmp-*`` files, which the next run removes. No process ever writes another's file, and no
parallel-HDF5 driver is needed. A shard that exists is a finished case; resuming computes the others.

Merged file (``FORMAT_VERSION`` 1)
    root attributes
        ``format_version``, ``package_version``, ``git_revision``, ``config`` (resolved campaign
        configuration, JSON), ``seed``, ``dataset``, ``simulator``, ``options`` (JSON), ``limit``,
        ``fuel_flow_scale``, ``rpm_scale``, ``n_cases``, ``n_cases_done``, ``n_cases_failed``, ``n_points``
    ``points/<column>``
        one 1-D dataset per simulated column, all cases concatenated in dataset order, plus ``case_id``;
        gzip + shuffle; attribute ``units`` on every one
    ``cases/<field>``
        one row per case of the dataset (done or failed): ``case_id``, ``commute_index``, ``commute``,
        ``<parameter>_level`` and ``<parameter>`` for the six, ``fuel_flow_scale``, ``rpm_scale``,
        ``status`` (0 done, 1 failed), ``start_row``, ``n_points``; ``units`` on every one
    ``failed/case_id``, ``failed/error``
        failed cases and their errors (also listed in ``cases`` with status 1, no points written)

No timestamps are stored, so an interrupted-and-resumed campaign merges to the same file as an
uninterrupted one.
"""

from __future__ import annotations

import functools
import json
import os
import subprocess
from pathlib import Path

import numpy as np

from pmodes.campaign.cases import unit_of
from pmodes.campaign.config import PARAMETERS, parameter_names
from pmodes.provenance import physics_digest

FORMAT_VERSION = 1
_CHUNK_POINTS = 1 << 16


class StoreError(RuntimeError):
    """The output directory holds data that cannot be combined with this run."""


def parts_dir(out_dir: Path, dataset: str) -> Path:
    return Path(out_dir) / f"{dataset}.parts"


def shard_path(parts: Path, case) -> Path:
    return Path(parts) / f"c{case.commute_index:02d}" / f"{case.case_id:06d}.h5"


def failure_path(parts: Path, case_id: int) -> Path:
    return Path(parts) / "failed" / f"{int(case_id):06d}.json"


def _tmp_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.tmp-{os.getpid()}")


def _h5py():
    import h5py

    return h5py


def write_shard(parts: Path, case, columns: dict, elapsed_s: float) -> Path:
    """Write one finished case to its shard atomically (temporary file in the same directory, then rename)."""
    h5py = _h5py()
    path = shard_path(parts, case)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _tmp_name(path)
    with h5py.File(tmp, "w", track_order=True) as f:
        f.attrs["case_id"] = int(case.case_id)
        f.attrs["elapsed_s"] = float(elapsed_s)
        f.attrs["pmodes_physics_digest"] = physics_digest()
        for name, values in columns.items():
            f.create_dataset(name, data=np.asarray(values), track_times=False)
            f[name].attrs["units"] = unit_of(name)
    os.replace(tmp, path)
    failure = failure_path(parts, case.case_id)
    if failure.exists():
        failure.unlink()  # a case that failed before and now succeeded is no longer failed
    return path


def write_failure(parts: Path, case, error: BaseException | str, traceback_text: str = "") -> Path:
    """Record a failed case (its error and traceback) atomically; no points are written for it."""
    path = failure_path(parts, case.case_id)
    path.parent.mkdir(parents=True, exist_ok=True)
    record = {
        "case_id": int(case.case_id),
        "error_type": type(error).__name__ if isinstance(error, BaseException) else "Error",
        "error": str(error),
        "traceback": traceback_text,
    }
    tmp = _tmp_name(path)
    tmp.write_text(json.dumps(record, indent=1), encoding="utf-8")
    os.replace(tmp, path)
    return path


def read_failure(parts: Path, case_id: int) -> dict | None:
    path = failure_path(parts, case_id)
    if not path.exists():
        return None
    return json.loads(path.read_text(encoding="utf-8"))


def remove_stale_temporaries(parts: Path) -> int:
    """Delete ``*.tmp-*`` files left by a killed run; return how many."""
    n = 0
    for tmp in Path(parts).glob("**/.*.tmp-*"):
        tmp.unlink(missing_ok=True)
        n += 1
    return n


def finished_case_ids(parts: Path, cases) -> set[int]:
    """Ids of the ``cases`` that have a shard in ``parts`` (one ``stat`` per case, nothing is opened)."""
    return {case.case_id for case in cases if shard_path(parts, case).exists()}


def check_manifest(parts: Path, fingerprint: dict) -> None:
    """Create the manifest, or check that the shards already there were made with the same fingerprint."""
    parts.mkdir(parents=True, exist_ok=True)
    path = parts / "manifest.json"
    if path.exists():
        existing = json.loads(path.read_text(encoding="utf-8"))
        if existing != fingerprint:
            changed = sorted(k for k in set(existing) | set(fingerprint) if existing.get(k) != fingerprint.get(k))
            raise StoreError(f"{parts} holds shards of a different campaign (differs in: {', '.join(changed)}); "
                             "delete that directory or choose another --out")
        return
    tmp = _tmp_name(path)
    tmp.write_text(json.dumps(fingerprint, sort_keys=True, indent=1), encoding="utf-8")
    os.replace(tmp, path)


@functools.lru_cache(maxsize=1)
def git_revision() -> str:
    """``git describe --always --dirty --abbrev=40`` of the source tree, or ``"unknown"`` outside git."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=40"], cwd=here,
                             capture_output=True, text=True, timeout=10, check=True)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _case_table(cases, status, start_row, n_points):
    table = {
        "case_id": (np.array([c.case_id for c in cases], dtype=np.int64), "1"),
        "commute_index": (np.array([c.commute_index for c in cases], dtype=np.int64), "1"),
        "commute": (np.array([c.commute for c in cases], dtype=object), "1"),
    }
    names = parameter_names(cases[0].engine) if len(cases) else PARAMETERS
    for k, name in enumerate(names):
        table[f"{name}_level"] = (np.array([c.level_indices[k] for c in cases], dtype=np.int64), "1")
        table[name] = (np.array([getattr(c, name) for c in cases], dtype=np.float64), unit_of(name))
    table["fuel_flow_scale"] = (np.array([c.fuel_flow_scale for c in cases], dtype=np.float64), "1")
    table["rpm_scale"] = (np.array([c.rpm_scale for c in cases], dtype=np.float64), "1")
    table["status"] = (np.asarray(status, dtype=np.int8), "1")
    table["start_row"] = (np.asarray(start_row, dtype=np.int64), "1")
    table["n_points"] = (np.asarray(n_points, dtype=np.int64), "1")
    return table


def merge(out_path: Path, parts: Path, cases, root_attrs: dict) -> dict:
    """Merge the shards of ``cases`` (in that order) into ``out_path`` atomically; return a summary.

    Cases without a shard must have a failure record; they appear in ``cases`` (status 1) and ``failed``.
    """
    h5py = _h5py()
    string = h5py.string_dtype()
    done, failed, lengths, columns = [], [], [], None
    for case in cases:
        path = shard_path(parts, case)
        if path.exists():
            with h5py.File(path, "r") as f:
                names = list(f.keys())
                if columns is None:
                    columns = {n: (f[n].dtype, f[n].attrs["units"]) for n in names}
                elif list(columns) != names:
                    raise StoreError(f"shard {path} has columns {names}, the first shard {list(columns)}")
                lengths.append(int(f[names[0]].shape[0]))
            done.append(case)
        else:
            record = read_failure(parts, case.case_id)
            if record is None:
                raise StoreError(f"case {case.case_id} has neither a shard nor a failure record in {parts}")
            failed.append((case, record))
    total = int(sum(lengths))
    status, start_row, n_points = [], [], []
    row, lengths_iter = 0, iter(lengths)
    done_ids = {c.case_id for c in done}
    for case in cases:
        if case.case_id in done_ids:
            n = next(lengths_iter)
            status.append(0), start_row.append(row), n_points.append(n)
            row += n
        else:
            status.append(1), start_row.append(row), n_points.append(0)
    out_path = Path(out_path)
    tmp = _tmp_name(out_path)
    with h5py.File(tmp, "w", track_order=True) as f:
        for key, value in root_attrs.items():
            f.attrs[key] = value
        f.attrs["n_cases"] = len(cases)
        f.attrs["n_cases_done"] = len(done)
        f.attrs["n_cases_failed"] = len(failed)
        f.attrs["n_points"] = total
        points = f.create_group("points", track_order=True)
        chunk = (max(1, min(total, _CHUNK_POINTS)),)
        target = {}
        for name, (dtype, units) in (columns or {}).items():
            target[name] = points.create_dataset(name, shape=(total,), dtype=dtype, chunks=chunk,
                                                 compression="gzip", compression_opts=4, shuffle=True,
                                                 track_times=False)
            target[name].attrs["units"] = units
        case_column = points.create_dataset("case_id", shape=(total,), dtype=np.int64, chunks=chunk,
                                            compression="gzip", compression_opts=4, shuffle=True,
                                            track_times=False)
        case_column.attrs["units"] = "1"
        row = 0
        for case, n in zip(done, lengths):
            with h5py.File(shard_path(parts, case), "r") as shard:
                for name in target:
                    target[name][row:row + n] = shard[name][()]
            case_column[row:row + n] = case.case_id
            row += n
        group = f.create_group("cases", track_order=True)
        for name, (values, units) in _case_table(cases, status, start_row, n_points).items():
            ds = group.create_dataset(name, data=values, dtype=string if values.dtype == object else values.dtype,
                                      track_times=False)
            ds.attrs["units"] = units
        group = f.create_group("failed", track_order=True)
        ids = np.array([c.case_id for c, _ in failed], dtype=np.int64)
        errors = np.array([f"{r['error_type']}: {r['error']}" for _, r in failed], dtype=object)
        group.create_dataset("case_id", data=ids, track_times=False).attrs["units"] = "1"
        group.create_dataset("error", data=errors, dtype=string, track_times=False).attrs["units"] = "1"
    os.replace(tmp, out_path)
    return {"n_cases": len(cases), "n_done": len(done), "n_failed": len(failed), "n_points": total}


def read_dataset(path) -> tuple[dict[str, np.ndarray], dict]:
    """Read a merged dataset file.

    Returns
    -------
    columns : dict of str -> ndarray
        Every ``points/`` column (all cases concatenated, dataset order), ``case_id`` included.
    attrs : dict
        The root attributes (``config`` and ``options`` decoded from JSON), plus ``units``
        ({column: unit}), ``cases`` ({field: array}, one row per case) and ``failed`` (list of
        ``{"case_id", "error"}``).
    """
    h5py = _h5py()
    with h5py.File(path, "r") as f:
        if "format_version" not in f.attrs or "points" not in f:
            raise StoreError(f"{path} is not a pMODES campaign dataset")
        columns = {name: ds[()] for name, ds in f["points"].items()}
        attrs = {key: (value.item() if isinstance(value, np.generic) else value) for key, value in f.attrs.items()}
        for key in ("config", "options"):
            if key in attrs:
                attrs[key] = json.loads(attrs[key])
        attrs["units"] = {name: str(ds.attrs["units"]) for name, ds in f["points"].items()}
        attrs["cases"] = {name: (ds.asstr()[()] if ds.dtype.kind == "O" else ds[()]) for name, ds in f["cases"].items()}
        attrs["failed"] = [{"case_id": int(i), "error": str(e)}
                           for i, e in zip(f["failed/case_id"][()], f["failed/error"].asstr()[()])]
    return columns, attrs

"""Which sources determine the numbers pMODES simulates, and one digest of them.

:func:`physics_sources` lists them: the thermochemistry, the engine core, the drive layer (settings, ECU,
per-second simulation), the vehicle models, the campaign's case definition, the JIT policy and the bundled
data (cycles, vehicles, commutes, campaign design). Command lines, plotting, the campaign's executors and
its store only move numbers around, so they are left out.

:func:`physics_digest` hashes them. Python sources are hashed by their syntax tree with docstrings removed
(``ast.dump``), so comments, docstrings and formatting do not count; TOML files by their parsed content;
other data files (the cycle and vehicle CSVs) by their bytes; the documentation beside the data not at all. The numba
cache directory (:mod:`pmodes.jit`), the ECU map cache (:mod:`pmodes.drive.calibration`) and the dataset
cache key of the study runner (:func:`experiments.data.cache_key`) are all keyed by it, and every HDF5 file
of a campaign carries it as the attribute ``pmodes_physics_digest``.

Hand-written rather than taken from a library: no packaging or caching library hashes "the code that
computes", and numba's own cache key looks only at the decorated function's file (numba issue #6845).
"""

from __future__ import annotations

import ast
import functools
import hashlib
import json
import tomllib
from pathlib import Path

__all__ = ["PHYSICS_PACKAGES", "physics_sources", "physics_digest", "normalised_source"]

PACKAGE_ROOT = Path(__file__).resolve().parent
#: Sub-packages whose every module determines the numbers (except the files in NON_PHYSICS_FILES).
PHYSICS_PACKAGES = ("thermo", "engine", "drive", "vehicle", "data")
#: Single modules outside those packages that determine the numbers.
PHYSICS_MODULES = ("jit.py", "campaign/cases.py", "campaign/design.py", "campaign/config.py")
#: Files inside PHYSICS_PACKAGES that only read, print or draw.
NON_PHYSICS_FILES = ("cli.py", "plot.py", "__main__.py")
#: Documentation (READMEs, licences) next to the data.
NON_PHYSICS_SUFFIXES = (".md", ".txt")


def physics_sources() -> list[Path]:
    """The files that determine the simulated numbers, in a stable (relative path) order."""
    paths = [PACKAGE_ROOT / name for name in PHYSICS_MODULES]
    for package in PHYSICS_PACKAGES:
        for path in (PACKAGE_ROOT / package).rglob("*"):
            if (path.is_file() and path.name not in NON_PHYSICS_FILES and path.suffix not in NON_PHYSICS_SUFFIXES
                    and "__pycache__" not in path.parts):
                paths.append(path)
    return sorted((p for p in paths if p.exists()), key=lambda p: p.relative_to(PACKAGE_ROOT).as_posix())


_DOCUMENTED = (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)
# Docstrings and the definitions that carry them are statements: the walk never descends into expressions,
# which are most of a tree's nodes (it runs at every import of pmodes.jit).
_STATEMENT_LEVEL = (ast.stmt, ast.excepthandler, ast.match_case)


def _strip_docstrings(tree: ast.AST) -> ast.AST:
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, _DOCUMENTED):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                node.body = body[1:] or [ast.Pass()]
        stack.extend(child for child in ast.iter_child_nodes(node) if isinstance(child, _STATEMENT_LEVEL))
    return tree


def normalised_source(path: Path) -> bytes:
    """What of a file counts: a Python module's syntax tree without docstrings, a TOML file's parsed content
    (comments and layout do not count), or a data file's bytes."""
    if path.suffix == ".toml":
        return json.dumps(tomllib.loads(path.read_text(encoding="utf-8")), sort_keys=True).encode()
    if path.suffix != ".py":
        return path.read_bytes()
    tree = _strip_docstrings(ast.parse(path.read_bytes(), filename=str(path)))
    return ast.dump(tree, annotate_fields=False, include_attributes=False).encode()


@functools.lru_cache(maxsize=1)
def physics_digest() -> str:
    """SHA-256 (16 hex digits) over :func:`physics_sources`, each named by its path in the package."""
    digest = hashlib.sha256()
    for path in physics_sources():
        digest.update(path.relative_to(PACKAGE_ROOT).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(normalised_source(path)).digest())
    return digest.hexdigest()[:16]

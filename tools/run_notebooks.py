"""Execute every figure notebook under notebooks/ headless (nbclient), failing loudly on the first error.

    python tools/run_notebooks.py                    # all notebooks/*.ipynb, figures to $MALTESE_FIGURES_DIR
    python tools/run_notebooks.py scatter times      # only these (names or paths)
    python tools/run_notebooks.py --executed-dir out # also keep the executed copies

The notebooks read ``$MLFLOW_TRACKING_URI`` (default the project store) and write figures to
``$MALTESE_FIGURES_DIR`` (default ``<repo>/figures``). The kernel is this interpreter: the ``python3``
kernelspec's ``python`` is replaced by ``sys.executable`` by jupyter_client, and the repository's ``src`` is
put first on the kernel's ``PYTHONPATH`` so that this checkout's ``experiments`` is the one imported.
The notebooks on disk are never rewritten.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"


def _resolve(names):
    if not names:
        found = sorted(NOTEBOOKS.glob("*.ipynb"))
        if not found:
            raise SystemExit(f"no notebooks in {NOTEBOOKS}")
        return found
    paths = []
    for name in names:
        path = Path(name)
        if not path.suffix:
            path = NOTEBOOKS / f"{name}.ipynb"
        if not path.is_file():
            raise SystemExit(f"no notebook {path}")
        paths.append(path.resolve())
    return paths


def execute(path: Path, timeout: int = 600, executed_dir: Path | None = None) -> None:
    """Run one notebook in a fresh kernel with its folder as working directory; raise on a failing cell."""
    import nbformat
    from nbclient import NotebookClient

    book = nbformat.read(path, as_version=4)
    client = NotebookClient(book, timeout=timeout, kernel_name="python3", allow_errors=False,
                            resources={"metadata": {"path": str(path.parent)}})
    try:
        client.execute()
    finally:
        if executed_dir is not None:
            executed_dir.mkdir(parents=True, exist_ok=True)
            nbformat.write(book, executed_dir / path.name)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="*", help="names (scatter) or paths; default all of notebooks/")
    parser.add_argument("--timeout", type=int, default=600, help="seconds per cell")
    parser.add_argument("--executed-dir", type=Path, default=None, help="write the executed notebooks here")
    args = parser.parse_args(argv)
    from nbclient.exceptions import CellExecutionError

    src = str(ROOT / "src")
    os.environ["PYTHONPATH"] = os.pathsep.join([src, *filter(None, [os.environ.get("PYTHONPATH")])])
    os.environ.setdefault("MPLBACKEND", "Agg")
    for path in _resolve(args.notebooks):
        start = time.perf_counter()
        try:
            execute(path, args.timeout, args.executed_dir)
        except CellExecutionError as err:
            print(f"FAILED {path.name}:\n{err}", file=sys.stderr)
            return 1
        print(f"ok {path.name} ({time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

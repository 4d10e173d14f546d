"""``python -m pmodes ...``: see :mod:`pmodes.cli`."""

from pmodes.cli import main

# Guarded: mpi4py.futures workers (``mpiexec ... python -m mpi4py.futures -m pmodes ...``) and spawned
# processes import the main module under another name and must not run the command again.
if __name__ == "__main__":
    raise SystemExit(main())

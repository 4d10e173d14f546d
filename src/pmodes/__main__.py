"""``python -m pmodes ...``: see :mod:`pmodes.cli`."""

from pmodes.cli import main

raise SystemExit(main())

"""Command line of pMODES: ``python -m pmodes <command> ...`` (argparse; pmodes never imports hydra).

Each command lives in its own module with ``add_parser(subparsers)``, which sets ``handler`` on its parser;
:data:`COMMAND_MODULES` lists them in the order of ``--help``.

Commands
    cycle   simulate one engine operating point and print its outputs (table or ``--json``).
    drive   simulate drive cycles (vehicle, ECU, engine) second by second.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMAND_MODULES = ("pmodes.engine.cli", "pmodes.drive.cli", "pmodes.campaign.cli")


#: Errors in the user's input every command reports as one line: a bad value, an unknown name, an unreadable file.
USER_ERRORS = (ValueError, KeyError, OSError)


def report_user_errors(command: str, run, args, errors=USER_ERRORS) -> int:
    """``run(args)``, with the ``errors`` of the user's input printed as one line ``pmodes COMMAND: message``
    and exit status 2 (commands add their own, e.g. the engine's SimulationError)."""
    try:
        return run(args)
    except errors as exc:
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"pmodes {command}: {message}", file=sys.stderr)
        return 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m pmodes", description="pMODES engine and vehicle simulator")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).add_parser(subparsers)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.handler(args) or 0)

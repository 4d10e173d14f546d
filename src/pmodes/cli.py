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


def report_user_errors(command: str, run, args) -> int:
    """``run(args)``, with an error in the user's input (a bad value, an unknown name, an unreadable file, an
    operating point the engine cannot simulate) printed as one line ``pmodes COMMAND: message``; exit status 2."""
    from pmodes.engine import SimulationError

    try:
        return run(args)
    except (ValueError, KeyError, OSError, SimulationError) as exc:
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

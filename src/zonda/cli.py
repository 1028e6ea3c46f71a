"""The ``zonda`` command line.

Sub-commands are registered in :data:`COMMANDS`; each has a ``configure(parser)`` and a
``run(args) -> int``. ``zonda config`` prints the default configuration (TOML or JSON) so a user
can start a configuration file from it.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass

__all__ = ["COMMANDS", "main"]


@dataclass(frozen=True)
class Command:
    """A sub-command: its help line, argument set-up and entry point."""

    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


def _configure_config(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--format", choices=("toml", "json"), default="toml", help="output format (default: toml)"
    )
    parser.add_argument(
        "--from",
        dest="source",
        default=None,
        help="validate and print this .json or .toml file instead of the defaults",
    )


def _run_config(args: argparse.Namespace) -> int:
    from zonda.config import ZondaConfig, dumps_toml

    cfg = ZondaConfig.from_file(args.source) if args.source else ZondaConfig()
    data = cfg.to_dict()
    sys.stdout.write(
        dumps_toml(data) if args.format == "toml" else json.dumps(data, indent=2) + "\n"
    )
    return 0


COMMANDS: dict[str, Command] = {
    "config": Command(
        "print the default (or a validated) configuration", _configure_config, _run_config
    ),
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    from zonda import __version__
    from zonda.errors import ZondaError

    parser = argparse.ArgumentParser(
        prog="zonda",
        description="Zero-shot object navigation in multi-floor buildings with moving people.",
    )
    parser.add_argument("--version", action="version", version=f"zonda {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, command in COMMANDS.items():
        command.configure(sub.add_parser(name, help=command.help, description=command.help))
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return COMMANDS[args.command].run(args)
    except (ZondaError, FileNotFoundError) as exc:
        print(f"zonda {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

"""The ``hexapod-cpg`` command. Each subcommand lives in its own module, which adds its
parser through ``register(subparsers)`` and sets ``func`` to the function that runs it."""

from __future__ import annotations

import argparse
import importlib
import sys

#: Modules that contribute subcommands, in the order ``--help`` lists them.
SUBCOMMAND_MODULES = (
    "server.figures",
    "server.serve",
    "server.backends.mboard_emulator",
    "server.experiments.cli",
    "server.compensation.cli",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hexapod-cpg",
        description="AMOSII hexapod driven by multiple chaotic CPGs: simulator, server, dashboard, experiments.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())

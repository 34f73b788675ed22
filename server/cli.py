"""The ``hexapod-cpg`` command. Each subcommand lives in its own module, which adds its
parser through ``register(subparsers)`` and sets ``func`` to the function that runs it."""

from __future__ import annotations

import argparse
import importlib
import sys
from importlib.metadata import PackageNotFoundError, version

#: Modules that contribute subcommands, in the order ``--help`` lists them.
SUBCOMMAND_MODULES = (
    "server.figures",
    "server.serve",
    "server.backends.mboard_emulator",
    "server.experiments.cli",
    "server.compensation.cli",
)


def package_version() -> str:
    """The installed package's version (``0+unknown`` when run from a source tree only)."""
    try:
        return version("hexapod-cpg")
    except PackageNotFoundError:
        return "0+unknown"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hexapod-cpg",
        description="AMOSII hexapod driven by multiple chaotic CPGs: simulator, server, dashboard, experiments.",
    )
    parser.add_argument("--version", action="version", version=f"hexapod-cpg {package_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())

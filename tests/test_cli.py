"""The ``hexapod-cpg`` command as a scripting user meets it: --version, help texts, and no
simulator banner where nothing simulates."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest
from live_server import REPO

from server.cli import build_parser, package_version


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "server.cli", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=60)


def subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices


def test_version():
    out = run("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"hexapod-cpg {package_version()}"


@pytest.mark.parametrize("command", ["figure", "serve", "compensate"])
def test_every_option_says_what_it_does(command):
    parser = subparsers()[command]
    assert parser.description
    assert [a.dest for a in parser._actions if not a.help] == []


def test_help_prints_no_pybullet_banner():
    for args in ([], ["serve"], ["experiment"], ["compensate"], ["figure"]):
        out = run(*args, "--help")
        assert out.returncode == 0 and "pybullet build time" not in out.stdout + out.stderr, args

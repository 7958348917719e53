"""Fixtures of the Python module's tests: the examples, the program (to compare messages
with the command line's) and a scratch folder per test."""

import os
import pathlib
import subprocess

import pytest

SOURCE = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def examples():
    return SOURCE / "examples"


@pytest.fixture(scope="session")
def program():
    """The shakedown program of the same build (ctest sets SHAKEDOWN_PROGRAM)."""
    path = os.environ.get("SHAKEDOWN_PROGRAM")
    if not path:
        pytest.skip("SHAKEDOWN_PROGRAM is not set (ctest sets it)")
    return path


def cli_error(program, *args):
    """The message the program prints for bad input (exit 2), without its prefix."""
    done = subprocess.run([program, *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    return done.stderr

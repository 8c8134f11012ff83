"""Fixtures of the pystarsim tests (run by ctest: python: *).

Environment (set by tests/CMakeLists.txt): PYTHONPATH holds the build's
python/ folder, STARSIM_CLI the starsim executable of the same build,
STARSIM_SOURCE_DIR the source tree.
"""
import os
import pathlib
import subprocess

import pytest


@pytest.fixture(scope="session")
def cli():
    path = os.environ.get("STARSIM_CLI")
    if not path:
        pytest.fail("STARSIM_CLI is not set: run the tests through ctest")
    return path


@pytest.fixture(scope="session")
def source_dir():
    return pathlib.Path(os.environ.get("STARSIM_SOURCE_DIR", pathlib.Path(__file__).parents[2]))


def run_cli(cli, *args, check=True):
    """starsim ARGS; returns (returncode, stdout, stderr)."""
    p = subprocess.run([cli, *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError("starsim %s failed (%d): %s" % (" ".join(map(str, args)), p.returncode, p.stderr))
    return p.returncode, p.stdout, p.stderr


def folder_files(d):
    """{relative path: bytes} of every file under d."""
    d = pathlib.Path(d)
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}

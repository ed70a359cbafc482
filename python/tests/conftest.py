"""Shared fixtures of the Python tests: the sdtk program and the source tree (set by ctest)."""
import json
import os
import subprocess

import pytest


@pytest.fixture(scope="session")
def source_dir():
    return os.environ.get("SDTK_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))


@pytest.fixture(scope="session")
def cli():
    """Runs `sdtk <args>`; returns (exit code, stdout, stderr)."""
    program = os.environ.get("SDTK_CLI")
    if not program:
        pytest.skip("SDTK_CLI is not set (ctest sets it)")

    def run(*args, cwd=None):
        r = subprocess.run([program, *args], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           timeout=300)
        return r.returncode, r.stdout, r.stderr

    return run


@pytest.fixture(scope="session")
def cli_json(cli):
    def run(*args, cwd=None):
        code, out, err = cli(*args, "--json", cwd=cwd)
        assert code == 0, err
        return json.loads(out)

    return run

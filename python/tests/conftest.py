"""Shared fixtures of the module's tests: the CLI the results are compared with.

CTest (python/CMakeLists.txt) puts the built module on PYTHONPATH and names the CLI in
$BODYSHAPE_CLI; run by hand as
    PYTHONPATH=build/python BODYSHAPE_CLI=build/bodyshape python3 -m pytest python/tests
"""
import os
import subprocess

import pytest


@pytest.fixture(scope="session")
def cli():
    """A function running the built `bodyshape` CLI: cli(*args, check=True) -> CompletedProcess."""
    path = os.environ.get("BODYSHAPE_CLI")
    if not path or not os.access(path, os.X_OK):
        pytest.fail("BODYSHAPE_CLI must name the built bodyshape program (got %r)" % path)

    def run(*args, check=True):
        r = subprocess.run([path, *map(str, args)], capture_output=True, text=True)
        if check and r.returncode != 0:
            raise AssertionError("bodyshape %s failed (%d):\n%s%s"
                                 % (" ".join(map(str, args)), r.returncode, r.stdout, r.stderr))
        return r

    return run

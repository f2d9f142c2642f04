"""Shared fixtures: the `bb` binary, the shipped scenarios and the independent reference."""
import json
import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared"


def _bb_path() -> pathlib.Path:
    env = os.environ.get("BB_BIN")
    if env:
        return pathlib.Path(env)
    for cand in (ROOT / "target" / "release" / "bb", ROOT / "target" / "debug" / "bb"):
        if cand.exists():
            return cand
    found = shutil.which("bb")
    if found:
        return pathlib.Path(found)
    pytest.exit("the bb binary was not found: build it with `cargo build --release -p bb-cli`", 2)


@pytest.fixture(scope="session")
def bb():
    path = _bb_path()

    def run(*args, check=True):
        proc = subprocess.run([str(path), *map(str, args)], capture_output=True, text=True)
        if check and proc.returncode != 0:
            raise AssertionError(f"bb {' '.join(map(str, args))} failed ({proc.returncode}):\n{proc.stderr}")
        return proc

    return run


@pytest.fixture(scope="session")
def reference():
    path = SHARED / "reference" / "reference.json"
    if not path.exists():
        pytest.fail(f"reference values missing: {path}")
    return json.loads(path.read_text())


@pytest.fixture(scope="session")
def scenarios():
    return ROOT / "scenarios"

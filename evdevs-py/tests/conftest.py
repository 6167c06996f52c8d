"""Shared fixtures: the repository root as working directory, and the `evdevs` binary the
results are compared with (EVDEVS_BIN, else target/release/evdevs, else target/debug/evdevs;
missing is an error, not a skip: the parity tests are the point)."""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MODELS = sorted((ROOT / "models").glob("*.ron"))


def _find_bin():
    env = os.environ.get("EVDEVS_BIN")
    if env:
        return Path(env)
    for profile in ("release", "debug"):
        p = ROOT / "target" / profile / "evdevs"
        if p.exists():
            return p
    raise RuntimeError(
        "no evdevs binary: build it (cargo build) or set EVDEVS_BIN; the tests compare with it"
    )


@pytest.fixture(autouse=True)
def at_root(monkeypatch):
    """Every test runs from the repository root, as the README's commands do."""
    monkeypatch.chdir(ROOT)


@pytest.fixture(scope="session")
def cli():
    """Runs the CLI: `cli("run", ...)` → CompletedProcess (text), checked."""
    binary = _find_bin()

    def run(*args, check=True):
        p = subprocess.run([str(binary), *map(str, args)], cwd=ROOT, capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"evdevs {' '.join(map(str, args))} failed:\n{p.stderr}")
        return p

    return run


@pytest.fixture(scope="session")
def cli_json(cli):
    def run(*args):
        return json.loads(cli(*args).stdout)

    return run

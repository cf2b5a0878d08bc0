"""Shared fixtures of the Python package's tests (run by ctest: tests/CMakeLists.txt)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SOURCE_DIR = Path(os.environ.get("FREEFLOAT_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BINARY = os.environ.get("FREEFLOAT_BINARY", str(SOURCE_DIR / "build" / "app" / "freefloat"))


@pytest.fixture(scope="session")
def freefloat_binary() -> str:
    if not Path(BINARY).exists():
        pytest.fail(f"the freefloat binary is missing at {BINARY}: build the project first")
    return BINARY


@pytest.fixture(scope="session")
def source_dir() -> Path:
    return SOURCE_DIR


def run_json_lines(args):
    """Runs the freefloat binary and parses its stdout as JSON lines."""
    done = subprocess.run([BINARY, *args], check=True, capture_output=True, text=True)
    return [json.loads(line) for line in done.stdout.splitlines() if line.strip()]


def run_python(code: str, extra_path=None, timeout=120, **kwargs):
    """Runs `code` in a fresh interpreter with the package (and extra_path) importable."""
    env = dict(os.environ)
    paths = [p for p in [extra_path, env.get("PYTHONPATH")] if p]
    env["PYTHONPATH"] = os.pathsep.join(str(p) for p in paths)
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=timeout, **kwargs)


@pytest.fixture(scope="session")
def build_python_path() -> str:
    """The folder holding the freefloat package under test (for child interpreters)."""
    import freefloat

    return str(Path(freefloat.__file__).resolve().parents[1])

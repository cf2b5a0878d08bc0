"""`cmake --install` puts an importable package into the interpreter's site-packages."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.skipif(not os.environ.get("FREEFLOAT_BUILD_DIR") or shutil.which("cmake") is None,
                    reason="needs the build directory (set by ctest) and cmake")
def test_cmake_install_gives_an_importable_package(tmp_path):
    build = os.environ["FREEFLOAT_BUILD_DIR"]
    done = subprocess.run(["cmake", "--install", build, "--prefix", str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    packages = list(tmp_path.glob("lib/python3.*/*-packages/freefloat"))
    assert len(packages) == 1, list(tmp_path.rglob("freefloat*"))
    package = packages[0]
    for name in ["__init__.py", "spaces.py", "_core.pyi", "py.typed"]:
        assert (package / name).exists(), name
    assert list(package.glob("_core*.so"))
    # A fresh interpreter with only the installed copy (not the build tree) on its path.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(package.parent)
    probe = subprocess.run(
        [sys.executable, "-c",
         "import freefloat; print(freefloat.__file__); print(freefloat.make('reach').reset(seed=1)[0].shape)"],
        env=env, capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert probe.returncode == 0, probe.stderr
    where, shape = probe.stdout.split()
    assert Path(where).parent == package and shape == "(43,)"

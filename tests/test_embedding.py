"""A machine builder's path: install the C++ core alone, then build and run the example
against the installed CMake package with find_package(contourlab)."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_install_and_build_example(tmp_path):
    cmake = shutil.which("cmake")
    # cmake is a declared test dependency: its absence is a broken test environment, not a skip.
    assert cmake is not None, "cmake is not installed (pip install cmake, part of the test extras)"
    gen = ["-G", "Ninja"] if shutil.which("ninja") else []
    build, prefix, example = tmp_path / "build", tmp_path / "prefix", tmp_path / "example"

    def run(*args):
        r = subprocess.run([*args], capture_output=True, text=True)
        assert r.returncode == 0, " ".join(map(str, args)) + "\n" + r.stdout[-3000:] + r.stderr[-3000:]
        return r.stdout

    run(cmake, "-S", ROOT, "-B", build, *gen, "-DCONTOURLAB_BUILD_TESTS=OFF", f"-DPython_EXECUTABLE={sys.executable}")
    run(cmake, "--build", build, "-j2")
    run(cmake, "--install", build, "--prefix", prefix)
    assert (prefix / "include" / "contourlab" / "contourlab.hpp").is_file()
    configs = list(prefix.glob("lib*/cmake/contourlab/contourlabConfig.cmake"))
    assert configs and (configs[0].parent / "contourlabConfigVersion.cmake").is_file()
    assert "find_dependency(Eigen3" in configs[0].read_text()
    # The example finds Eigen through the installed config's find_dependency; tell CMake
    # where the cmeel-eigen prefix is the same way a user would (CMAKE_PREFIX_PATH).
    eigen_prefixes = [str(p / "cmeel.prefix") for p in map(Path, sys.path) if (p / "cmeel.prefix").is_dir()]
    prefix_path = ";".join([str(prefix), *eigen_prefixes])
    run(cmake, "-S", ROOT / "cpp" / "examples", "-B", example, *gen, f"-DCMAKE_PREFIX_PATH={prefix_path}")
    run(cmake, "--build", example)
    exe = example / "paper_circle"
    out = run(exe)
    errors = dict(re.findall(r"^(\S+)\s+max contour error \(second half\) ([0-9.]+) mm", out, re.M))
    assert set(errors) == {"p", "rhc"}, out
    # P control on the paper circle: about 1.6 mm of radial error (see tests/test_loop.py);
    # the contouring controller removes nearly all of it.
    assert 1.4 < float(errors["p"]) < 1.8
    assert float(errors["rhc"]) < float(errors["p"]) / 100

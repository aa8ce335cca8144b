"""generated/c/CMakeLists.txt: a firmware project includes the library in one line; the README's
C example builds against it (double, float, double with H8_USE_FMA=ON) and runs; a project
compiled with -ffast-math fails to build the library (the #error guard)."""
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _project(tmp_path):
    readme = (ROOT / "README.md").read_text()
    example = re.search(r"```c\n(#include \"h8_robot.h\".*?)```", readme, re.S).group(1)
    (tmp_path / "main.c").write_text(example + "\nint main(void) { return plan() == 8 ? 0 : 1; }\n")
    (tmp_path / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\nproject(user C)\n"
        f"add_subdirectory({(ROOT / 'generated' / 'c').as_posix()} hybrid8)\n"
        "add_executable(user main.c)\ntarget_link_libraries(user PRIVATE h8_robot)\n")


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not installed")
def test_fast_math_project_does_not_build(tmp_path):
    _project(tmp_path)
    subprocess.run(["cmake", "-S", str(tmp_path), "-B", str(tmp_path / "build"),
                    "-DCMAKE_C_FLAGS=-O2 -ffast-math"], check=True, capture_output=True)
    proc = subprocess.run(["cmake", "--build", str(tmp_path / "build")], capture_output=True,
                          text=True)
    assert proc.returncode != 0 and "IEEE" in proc.stdout + proc.stderr


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not installed")
@pytest.mark.parametrize("real,fma", [("double", False), ("float", False), ("double", True)])
def test_readme_example_builds_with_cmake(tmp_path, real, fma):
    _project(tmp_path)
    flag = "-DH8_FLOAT=ON" if real == "float" else "-DH8_FLOAT=OFF"
    fma_flag = "-DH8_USE_FMA=ON" if fma else "-DH8_USE_FMA=OFF"
    subprocess.run(["cmake", "-S", str(tmp_path), "-B", str(tmp_path / "build"), flag, fma_flag,
                    "-DCMAKE_EXPORT_COMPILE_COMMANDS=ON",
                    "-DCMAKE_C_FLAGS=-Wall -Wextra -Werror -pedantic"], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(tmp_path / "build")], check=True, capture_output=True)
    assert subprocess.run([str(tmp_path / "build" / "user")]).returncode == 0
    # H8_USE_FMA=ON also lets GCC/Clang contract a*b + c in the library (ISO C mode does not)
    commands = json.loads((tmp_path / "build" / "compile_commands.json").read_text())
    library = [c["command"] for c in commands if c["file"].endswith("h8_robot.c")]
    assert library and all(("-ffp-contract=fast" in c) == fma for c in library)
    assert all("-ffp-contract" not in c["command"] for c in commands if c["file"].endswith("main.c"))

"""The firmware example of docs/dynamics.md (docs/examples/control_loop.c) compiles against the
generated C, double and float, with -Wall -Wextra -Werror, and does what it says: the gravity
torques hold the robot (its forward-dynamics acceleration is round-off), and computed-torque
tracking through the generated forward dynamics reduces a 2 degree error to under 0.01 degree
(the discretisation of the 1 kHz semi-implicit Euler plant, not the model: plant and controller
share the model)."""
from __future__ import annotations

import subprocess

import pytest

try:
    from validate import cbuild
except ImportError:  # pragma: no cover
    import cbuild

EXAMPLE = cbuild.ROOT / "docs" / "examples" / "control_loop.c"

if cbuild.missing(cbuild.default_cc()):
    pytest.skip(f"no C compiler ({cbuild.default_cc()!r} not on PATH)", allow_module_level=True)


@pytest.mark.parametrize("real", ["double", "float"])
def test_control_loop_example(tmp_path, real):
    binary = tmp_path / "control_loop"
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror"] + (["-DH8_FLOAT"] if real == "float" else [])
    cbuild.compile_c([cbuild.default_cc(), *flags, f"-I{cbuild.C_DIR}", EXAMPLE,
                      cbuild.C_DIR / "h8_robot.c", "-o", binary, "-lm"])
    out = subprocess.run([binary], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    values = dict(line.split() for line in out.stdout.splitlines())
    hold = float(values["hold_max_acceleration"])
    start, end = float(values["tracking_error_start"]), float(values["tracking_error_end"])
    assert hold < (1e-9 if real == "double" else 1e-2)        # rad/s^2
    assert abs(start - 0.0349) < 1e-3                          # the 2 degree initial error
    assert end < 1.75e-4                                       # 0.01 degree

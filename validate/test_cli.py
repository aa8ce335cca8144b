"""The command line: documented JSON keys, every IK solution verified, clean errors."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def num(value):
    return repr(float(value))


def hybrid8(*args):
    return subprocess.run([sys.executable, "-m", "hybrid8", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def test_fk_json():
    result = hybrid8("fk", "--phi", "70", "85", "65", "--theta", "45", "50", "160", "60", "35", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert len(data["platform"]) == 3 and np.array(data["T"]).shape == (4, 4)
    assert data["units"]["phi"] == "deg"


def test_ik_point_axis_lists_every_solution_verified():
    fk = json.loads(hybrid8("fk", "--phi", "70", "85", "65", "--theta", "45", "50", "160", "60", "35", "--json").stdout)
    T = np.array(fk["T"])
    args = ["ik", "--platform", *map(num, fk["platform"]), "--point", *map(num, T[:3, 3]),
            "--axis", *map(num, T[:3, 0]), "--json"]
    data = json.loads(hybrid8(*args).stdout)
    assert len(data["solutions"]) == 64
    for s in data["solutions"]:
        assert set(s) >= {"phi", "theta", "branch", "residual", "within_limits"}
        assert s["residual"] < 1e-9
    within = json.loads(hybrid8(*args, "--within-limits").stdout)["solutions"]
    assert 0 < len(within) < 64 and all(s["within_limits"] for s in within)


def test_ik_pose_paper_example():
    fk = json.loads(hybrid8("fk", "--phi", "70", "85", "65", "--theta", "45", "50", "160", "60", "35", "--json").stdout)
    data = json.loads(hybrid8("ik", "--platform", *map(num, fk["platform"]),
                              "--pose", *map(num, np.array(fk["T"]).ravel()), "--json").stdout)
    assert len(data["solutions"]) == 16 and max(s["residual"] for s in data["solutions"]) < 1e-9


def test_ik_pose_not_reachable_by_5dof_arm():
    fk = json.loads(hybrid8("fk", "--phi", "70", "85", "65", "--theta", "45", "50", "160", "60", "35", "--json").stdout)
    T = np.array(fk["T"])
    c, s = np.cos(0.3), np.sin(0.3)
    T[:3, :3] = T[:3, :3] @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    result = hybrid8("ik", "--platform", *map(num, fk["platform"]), "--pose", *map(num, T.ravel()))
    assert result.returncode == 2
    assert "not reachable by the 5-DOF arm" in result.stderr and "Traceback" not in result.stderr


def test_example_json():
    data = json.loads(hybrid8("example", "--json").stdout)
    assert [r["status"] for r in data["rows"]][1] == "reproduced"
    assert all({"paper", "status", "residual", "cause"} <= set(r) for r in data["rows"])


def test_robot_prints_the_default_and_round_trips(tmp_path):
    text = hybrid8("robot").stdout
    assert "[parallel]" in text
    mine = tmp_path / "mine.toml"
    mine.write_text(text)
    assert hybrid8("fk", "--robot", str(mine), "--phi", "70", "85", "65", "--theta", "0", "0", "0", "0", "0").returncode == 0


@pytest.mark.parametrize("args, message", [
    (["fk", "--phi", "70", "85", "--theta", "0", "0", "0", "0", "0"], "expected 3 arguments"),
    (["fk", "--phi", "70", "85", "nan", "--theta", "0", "0", "0", "0", "0"], "not a finite number"),
    (["fk", "--phi", "70", "85", "x", "--theta", "0", "0", "0", "0", "0"], "is not a number"),
    (["fk", "--phi", "0", "0", "0", "--theta", "0", "0", "0", "0", "0"], "cannot assemble"),
    (["ik", "--platform", "0", "0", "5", "--point", "0", "0", "5", "--axis", "1", "0", "0"], "outside the workspace"),
    (["ik", "--platform", "0", "0", "1.9", "--point", "0", "0", "5", "--axis", "1", "0", "0"], "outside the workspace"),
    (["ik", "--platform", "0", "0", "1.9", "--point", "0", "0", "2", "--axis", "0", "0", "0"], "must not be zero"),
    (["ik", "--platform", "0", "0", "1.9"], "give --pose"),
    (["fk", "--robot", "/nonexistent.toml", "--phi", "0", "0", "0", "--theta", "0", "0", "0", "0", "0"], "cannot read"),
    (["generate", "--prefix", "Bad"], "prefix"),
])
def test_bad_input_gives_a_clear_message(args, message):
    result = hybrid8(*args)
    assert result.returncode == 2
    assert message in result.stderr, result.stderr
    assert "Traceback" not in result.stderr


def test_readme_python_examples_run(monkeypatch, capsys):
    """Every ``python`` block of the README (the API example and the NumPy one), from the root."""
    import re
    readme = (ROOT / "README.md").read_text()
    examples = re.findall(r"```python\n(.*?)```", readme, re.S)
    assert len(examples) >= 2 and any("hybrid8.plan(" in e for e in examples)
    monkeypatch.chdir(ROOT)
    for example in examples:
        exec(compile(example, "README.md", "exec"), {})

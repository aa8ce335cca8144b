"""The package and the repository around it: one import name, the version, `python -m`, the
robot-file schema shown in the README, nothing naming a path outside the repository."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

import hybrid8
from hybrid8.robot import RobotFileError, default_robot_text, load_robot
from hybrid8.robot_schema import SCHEMA, schema_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_python_dash_m_and_version():
    result = subprocess.run([sys.executable, "-m", "hybrid8", "--version"], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0 and result.stdout.strip() == f"hybrid8 {hybrid8.__version__}"


def test_readme_shows_exactly_the_schema_table():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    table = readme.split("<!-- robot-schema:start -->\n")[1].split("<!-- robot-schema:end -->")[0]
    assert table == schema_markdown()


def test_default_robot_file_sets_every_key_explicitly():
    """The embedded file documents every key: no key is left to a default."""
    text = default_robot_text()
    for key in SCHEMA:
        if key.name == "description":
            continue
        assert re.search(rf"^{key.name} = ", text, re.M), key.name


def _without_line(text, table, key, occurrence=0):
    """The robot file with the `occurrence`-th line `key = ...` of `table` removed."""
    lines = text.splitlines(keepends=True)
    current, seen = None, 0
    for index, line in enumerate(lines):
        header = re.match(r"^\[\[?([a-z.]+)\]\]?", line)
        if header:
            current = header.group(1)
            if current == table == "serial.link":
                seen += 1
            continue
        if current == table and re.match(rf"^{key} = ", line):
            if table != "serial.link" or seen - 1 == occurrence:
                return "".join(lines[:index] + lines[index + 1:])
    raise AssertionError(f"{table} {key} not found")


REQUIRED = [(k.table, k.name) for k in SCHEMA if k.required and k.table != "codegen"]


@pytest.mark.parametrize("table, key", REQUIRED, ids=[f"{t}.{k}" for t, k in REQUIRED])
def test_deleting_any_required_key_is_a_one_line_error_naming_it(table, key):
    for occurrence in ([0, 4] if table == "serial.link" else [0]):
        text = _without_line(default_robot_text(), table, key, occurrence)
        with pytest.raises(RobotFileError) as error:
            load_robot(text=text)
        message = str(error.value)
        where = f"serial.link #{occurrence + 1}" if table == "serial.link" else table
        assert f"[{where}] {key}: missing key" in message and "\n" not in message


def test_deleting_every_link_table_is_an_error():
    text = default_robot_text()
    text = text[:text.index("[[serial.link]]")]
    with pytest.raises(RobotFileError, match=r"\[serial\] link: missing"):
        load_robot(text=text)


@pytest.mark.parametrize("old, new, message", [
    ('name = "paper"', 'name = "paper\\n"', "[robot] name: must be an identifier"),
    ("L1 = 0.310", "L1 = 1e300", "[serial] L1: must lie in"),
    ("L1 = 0.310", "L1 = 1e-300", "[serial] L1: must lie in"),
    ("m_p = 3.0", "m_p = 1e300", "[parallel] m_p: must lie in"),
    ("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, -1e300]", "[robot] gravity[2]: must lie in"),
    ("phi_limits = [[-60.0, 150.0], [-60.0, 150.0], [-60.0, 150.0]]",
     "phi_limits = [[-1e308, 150.0], [-60.0, 150.0], [-60.0, 150.0]]", "phi_limits[0][0]: must lie in"),
])
def test_values_the_code_cannot_compute_are_refused(old, new, message):
    text = default_robot_text()
    assert old in text
    with pytest.raises(RobotFileError) as error:
        load_robot(text=text.replace(old, new, 1))
    assert message in str(error.value)


def test_prefix_with_trailing_newline_is_refused():
    with pytest.raises(RobotFileError, match="prefix"):
        load_robot(prefix="h8_\n")


def test_robot_file_must_be_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(default_robot_text().replace("paper's", "paper\xe9").encode("latin-1"))
    with pytest.raises(RobotFileError, match="not UTF-8"):
        load_robot(path)
    with pytest.raises(RobotFileError, match="empty"):
        load_robot("")


def test_no_tracked_file_names_a_path_outside_the_repository():
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    if not files:
        pytest.skip("not a git checkout")
    # spelt in pieces so that this file does not match itself
    pattern = re.compile("|".join([r"\.\./" + "shared", "/" + "work/", "/" + "tmp/[a-z]",
                                   "DESIGN" + r"\.md"]))
    offenders = [name for name in files if (ROOT / name).is_file()
                 and pattern.search((ROOT / name).read_text(encoding="utf-8", errors="replace"))]
    assert offenders == []


def test_wheel_holds_one_top_level_package_and_the_generated_c(tmp_path):
    """`pip wheel .`: the only top-level package is hybrid8; the C, templates and the robot file
    travel with it."""
    import zipfile
    result = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w",
                             str(tmp_path), str(ROOT)], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    (wheel,) = tmp_path.glob("hybrid8-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")} == {"hybrid8"}
    for needed in ["hybrid8/c/h8_robot.h", "hybrid8/c/h8_robot.c", "hybrid8/c/CMakeLists.txt",
                   "hybrid8/generated/kinematics.py", "hybrid8/default_robot.toml",
                   "hybrid8/templates/c/robot.c.jinja", "hybrid8/app/cli.py", "hybrid8/__main__.py"]:
        assert needed in names, needed

"""Robot files: the default loads; every kind of bad input gives one clear error naming the key."""
import pytest

from hybrid8.robot import RobotFileError, default_robot_text, load_robot


def edited(old, new):
    text = default_robot_text()
    if "phi_limits" in new:
        text = "\n".join(line for line in text.splitlines() if not line.startswith("phi_limits"))
    assert old in text, old
    return text.replace(old, new, 1)


def test_default_robot_is_the_papers():
    robot = load_robot()
    assert (robot.serial.L0, robot.serial.L1, robot.serial.L2, robot.serial.L3) == (0.05, 0.31, 0.37, 0.14)
    p = robot.parallel
    assert (p.a, p.b, p.r, p.h, p.beta, p.mode) == (1.0, 1.04, 0.19, 0.1, (0.0, 120.0, 240.0), 1)
    assert len(robot.serial.links) == 5 and len(robot.joint_limits_deg) == 8


@pytest.mark.parametrize("old, new, message", [
    ("L1 = 0.310", "L1 = -0.31", "[serial] L1: must be positive"),
    ("L1 = 0.310", "", "[serial] L1: missing key"),
    ("L2 = 0.370", 'L2 = "long"', "[serial] L2: must be a number"),
    ("b = 1.04", "b = 0.0", "[parallel] b: must be positive"),
    ("b = 1.04", "b = 0.05\nphi_limits = [[0.0, 30.0], [0.0, 30.0], [0.0, 30.0]]",
     "[parallel] b: the parallel robot cannot assemble"),
    ("mode = 1 ", "mode = 2 ", "[parallel] mode: must be 1"),
    ("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, -9.81]", "[robot] gravity: must be a list of 3"),
    ('name = "paper"', 'name = "x*/ evil()"', "[robot] name: must be an identifier"),
    ("beta = [0.0, 120.0, 240.0]", "beta = [0.0, 0.0, 240.0]", "[parallel] beta: legs 1 and 2"),
    ("mass = 2.0", "mass = -2.0", "[serial.link #1] mass: must be positive"),
    ("inertia = [0.0035, 0.0035, 0.0036, 0.0, 0.0, 0.0]", "inertia = [0.001, 0.001, 0.0036, 0.0, 0.0, 0.0]",
     "triangle inequality"),
    ("inertia = [0.0035, 0.0035, 0.0036, 0.0, 0.0, 0.0]", "inertia = [0.0035, 0.0035, 0.0036, 0.01, 0.0, 0.0]",
     "positive definite"),
    ("limits = [-170.0, 170.0]", "limits = [170.0, -170.0]", "lower limit must be below"),
    ("[serial]", "[serial]\nL9 = 1.0", "[serial] L9: unknown key"),
    ("L3 = 0.140", "L3 = nan", "[serial] L3: must be finite"),
])
def test_bad_robot_file_names_the_key(old, new, message):
    with pytest.raises(RobotFileError) as error:
        load_robot(text=edited(old, new))
    assert message in str(error.value)
    assert str(error.value).startswith("robot file <text>:")


def test_not_toml_and_unreadable_file(tmp_path):
    with pytest.raises(RobotFileError, match="not valid TOML"):
        load_robot(text="[robot\nname=")
    with pytest.raises(RobotFileError, match="cannot read it"):
        load_robot(tmp_path / "missing.toml")


def test_prefix_is_validated():
    with pytest.raises(RobotFileError, match="prefix"):
        load_robot(prefix="bad-prefix;")
    assert load_robot(prefix="arm_").prefix == "arm_"


def test_source_name_is_sanitised(tmp_path):
    path = tmp_path / "my robot*.toml"
    path.write_text(default_robot_text())
    assert load_robot(path).source == "my_robot_.toml"

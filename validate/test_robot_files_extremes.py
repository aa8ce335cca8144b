"""The explicit robot files of the robot-file test (validate/test_robot_files_generate.py), each
generated and checked the same way as its random draws: every length and mass at its lower
bound, every one at its upper bound, leg angles 1e-3 degrees apart, and a file CI's search drew
(a platform that assembles only in a thin sliver). A file of their own, so that pytest-xdist runs
them beside the random draws rather than after them."""
import pytest

import test_robot_files_generate as robot_files

CASES = {"smallest": robot_files.SMALLEST, "largest": robot_files.LARGEST,
         "close_legs": robot_files.CLOSE_LEGS, "thin_sliver": robot_files.THIN_SLIVER}

pytestmark = robot_files.pytestmark


@pytest.mark.parametrize("name", list(CASES))
def test_extreme_robot_file_generates_working_code(name):
    robot_files.check_robot(CASES[name])

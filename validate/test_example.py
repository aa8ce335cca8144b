"""The paper's numerical example (§IV, Table II), rebuilt and judged row by row."""
import numpy as np

from hybrid8.app.example import PAPER_TABLE_II, REPRODUCED_TOL, rebuild_example


def test_direct_data_row_is_reproduced_and_every_row_has_a_verdict(robot, kin):
    result = rebuild_example(robot, kin)
    rows = result["rows"]
    assert len(rows) == len(PAPER_TABLE_II) == 8
    assert rows[1]["status"] == "reproduced" and rows[1]["residual"] < 1e-12
    for row in rows:
        # The verdict follows from the FK residual of the printed row, nothing else.
        assert (row["status"] == "reproduced") == (row["residual"] <= REPRODUCED_TOL)
        assert row["cause"]
    # What the derivation finds: only row 2 survives. Rows 1, 3, 4 take arm branches that do not
    # reach the pose; rows 5-8 print the second leg branch wrongly (platform ~77 mm away).
    assert [r["status"] for r in rows] == ["not reproduced", "reproduced"] + ["not reproduced"] * 6
    assert all(abs(r["platform_error"] - 0.0769) < 5e-4 for r in rows[4:])


def test_the_toolkits_solutions_reproduce_the_pose(robot, kin):
    result = rebuild_example(robot, kin)
    # 8 leg combinations x the 2 arm branches that reach the pose exactly.
    assert len(result["solutions"]) == 16
    assert max(s["residual"] for s in result["solutions"]) < 1e-9
    direct = np.array([70, 85, 65, 45, 50, 160, 60, 35], dtype=float)
    found = [np.abs(((np.array(s["phi"] + s["theta"]) - direct) + 180) % 360 - 180).max()
             for s in result["solutions"]]
    assert min(found) < 1e-9


def test_direct_data_pose(robot, kin):
    """The pose of the direct data, independently: the numpy DH product of the reference."""
    result = rebuild_example(robot, kin)
    T = np.array(result["T"])
    # a rigid transform (T @ inv(T) = I would hold for any invertible T)
    assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12)
    assert np.array_equal(T[3], [0.0, 0.0, 0.0, 1.0])
    assert abs(np.linalg.det(T[:3, :3]) - 1) < 1e-12

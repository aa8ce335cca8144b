"""The library spine: ``hybrid8.model`` and its disk cache, the task functions against the
commands' JSON, docs/api.md executed, the robot record that travels with the data, and the
structure of ``hybrid8.app`` (no import cycle, no module over 800 lines)."""
from __future__ import annotations

import ast
import doctest
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hybrid8
from hybrid8.app import cli
from hybrid8.app.model import Model, ModelError
from hybrid8.robot import default_robot_text, load_robot

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "validate" / "data"
#: a robot file other than the embedded one: the paper robot with a longer upper arm
MINE = default_robot_text().replace('name = "paper"', 'name = "mine"').replace(
    "L1 = 0.310", "L1 = 0.330")


def run(capsys, *args):
    code = cli.main([str(a) for a in args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A private cache folder with ``mine.toml`` built in it once (by a first process)."""
    folder = tmp_path_factory.mktemp("api")
    (folder / "mine.toml").write_text(MINE)
    env = dict(os.environ, HYBRID8_CACHE=str(folder / "cache"))
    first = subprocess.run([sys.executable, "-c", "import hybrid8; print(hybrid8.model('mine.toml').origin)"],
                           cwd=folder, env=env, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    assert first.stdout.strip() == "built" and "deriving" in first.stderr
    return folder, env


def test_model_of_a_robot_file_comes_from_the_disk_cache_in_a_second_process(cache):
    folder, env = cache
    code = ("import sys, hybrid8\n"
            "m = hybrid8.model('mine.toml')\n"
            "p, T, status = m.kinematics.fk([1.2217, 1.4835, 1.1345], [0.785, 0.873, 2.793, 1.047, 0.611], 1)\n"
            "print(m.origin, m.name, 'sympy' in sys.modules, int(status))")
    second = subprocess.run([sys.executable, "-c", code], cwd=folder, env=env,
                            capture_output=True, text=True, timeout=120)
    assert second.returncode == 0, second.stderr
    assert second.stdout.split() == ["disk", "cache", "mine", "False", "0"]
    assert second.stderr == ""


def test_a_damaged_cache_entry_is_rebuilt_with_one_line(cache):
    folder, env = cache
    entries = list((folder / "cache" / "numpy").glob("mine-*"))
    assert len(entries) == 1
    source = entries[0] / "dynamics.py"
    original = source.read_bytes()
    source.write_bytes(original[: len(original) // 2])            # truncated
    again = subprocess.run([sys.executable, "-c", "import hybrid8; print(hybrid8.model('mine.toml').origin)"],
                           cwd=folder, env=env, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert again.stdout.strip() == "built" and "damaged" in again.stderr
    assert source.read_bytes() == original


def test_model_fields_backends_and_alias(tmp_path):
    m = hybrid8.model()
    assert isinstance(m, Model) and m.origin == "embedded" and m.file is None
    assert m.name == "paper" and m.sha256 == load_robot().sha256
    assert np.array_equal(m.limits_rad, np.radians(np.array(load_robot().joint_limits_deg)))
    with pytest.raises(Exception):                       # frozen
        m.backend = "compiled"
    with pytest.raises(ModelError, match="backend"):
        hybrid8.model(None, backend="fortran")
    assert hybrid8.load_numpy().kinematics is m.kinematics


def test_generate_output_is_importable_and_other_robots_refused(cache, tmp_path):
    folder, env = cache
    done = subprocess.run([sys.executable, "-m", "hybrid8", "generate", "--robot", "mine.toml",
                           "--quiet"], cwd=folder, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    code = ("import hybrid8\n"
            "m = hybrid8.model('mine.toml', generated='generated_mine')\n"
            "import numpy as np\n"
            "c = hybrid8.model('mine.toml')\n"
            "q = np.array([0.785, 0.873, 2.793, 1.047, 0.611])\n"
            "print(m.origin, c.origin, np.array_equal(m.kinematics.serial_fk(q), c.kinematics.serial_fk(q)))")
    out = subprocess.run([sys.executable, "-c", code], cwd=folder, env=env, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["generated", "folder", "disk", "cache", "True"]
    with pytest.raises(ModelError, match="generated from robot file mine.toml"):
        hybrid8.model(None, generated=folder / "generated_mine")


# --- the task functions equal the commands' JSON ------------------------------------------------

def test_plan_equals_the_command_report(tmp_path, capsys):
    seam = DATA / "seam_short.csv"
    report, joints = tmp_path / "report.json", tmp_path / "joints.csv"
    code, _, err = run(capsys, "plan", seam, "--report", report, "-o", joints, "--quiet")
    assert code == 0, err
    result = hybrid8.plan(None, seam)
    assert json.loads(json.dumps(result.as_json())) == json.loads(report.read_text())
    from hybrid8.app.trajectory_csv import read_csv
    written = read_csv(joints)
    assert np.array_equal(written.q, result.q) and np.array_equal(written.ddq, result.ddq)
    table = np.loadtxt(seam, delimiter=",", comments="#", skiprows=2)
    from_arrays = hybrid8.plan(None, table)
    assert np.array_equal(from_arrays.q, result.q)


def test_inverse_dynamics_equals_the_command_csv(tmp_path, capsys):
    from hybrid8.app.trajectory import demo_trajectory, write_csv
    t, q, dq, ddq = demo_trajectory(n=101)
    path = tmp_path / "demo.csv"
    write_csv(path, t, q, dq, ddq)
    code, out, err = run(capsys, "id", path, "--quiet")
    assert code == 0, err
    rows = [r for r in out.splitlines() if not r.startswith("#")][1:]
    table = np.array([r.split(",") for r in rows], dtype=float)
    result = hybrid8.inverse_dynamics_trajectory(None, path)
    assert np.array_equal(result.table(), table)
    assert np.array_equal(hybrid8.inverse_dynamics_trajectory(None, (t, q, dq, ddq)).tau, result.tau)


def test_workspace_equals_the_command_json(capsys):
    code, out, err = run(capsys, "workspace", "--resolution", "0.2", "--json", "--quiet")
    assert code == 0, err
    result = hybrid8.workspace(None, resolution_m=0.2)
    assert json.loads(json.dumps(result.as_json())) == json.loads(out)
    assert result["platform_m3"] == result.platform_m3


def test_energy_equals_the_command_json(capsys):
    scenario = DATA / "welding_process.toml"
    code, out, err = run(capsys, "energy", scenario, "--json", "--no-sensitivity")
    assert code == 0, err
    result = hybrid8.energy(scenario, sensitivity=False)
    assert json.loads(json.dumps(result.as_json())) == json.loads(out)


def test_api_page_examples_run(monkeypatch):
    monkeypatch.chdir(ROOT)
    result = doctest.testfile(str(ROOT / "docs" / "api.md"), module_relative=False,
                              optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 15 and result.failed == 0


# --- the robot travels with the data -------------------------------------------------------------

def test_plan_for_another_robot_then_id_without_robot_refuses_naming_both(cache, capsys, monkeypatch):
    folder, env = cache
    monkeypatch.setenv("HYBRID8_CACHE", env["HYBRID8_CACHE"])
    monkeypatch.chdir(folder)
    code, _, err = run(capsys, "plan", DATA / "seam_short.csv", "--robot", "mine.toml", "-o",
                       "joints_mine.csv", "--quiet")
    assert code == 0, err
    mine = load_robot(folder / "mine.toml")
    first = Path("joints_mine.csv").read_text().splitlines()[0]
    assert first == f"# hybrid8-robot: name=mine file=mine.toml sha256={mine.sha256}"
    code, out, err = run(capsys, "id", "joints_mine.csv", "-o", "torques.csv", "--quiet")
    assert code == 2 and out == "" and not Path("torques.csv").exists()
    assert len(err.strip().splitlines()) == 1
    assert "'mine'" in err and "'paper'" in err and mine.sha256[:16] in err
    other = folder / "other.toml"
    other.write_text(MINE.replace('name = "mine"', 'name = "other"').replace("L2 = 0.2", "L2 = 0.21"))
    code, _, err = run(capsys, "id", "joints_mine.csv", "--robot", other, "-o", "torques.csv", "--quiet")
    assert code == 2 and "'mine'" in err and "'other'" in err and not Path("torques.csv").exists()
    code, _, err = run(capsys, "id", "joints_mine.csv", "--robot", "mine.toml", "-o", "torques.csv",
                       "--quiet")
    assert code == 0, err
    assert Path("torques.csv").read_text().startswith(first + "\n")


def test_robot_template_has_a_name_to_change(capsys, tmp_path, monkeypatch):
    code, out, _ = run(capsys, "robot")
    assert code == 0 and 'name = "my_robot"' in out and 'name = "paper"' not in out
    monkeypatch.chdir(tmp_path)
    Path("mine.toml").write_text(out)
    code, _, err = run(capsys, "fk", "--robot", "mine.toml", "--phi", "70", "85", "65", "--theta",
                       "45", "50", "160", "60", "35")
    assert code == 0 and "template's name 'my_robot'" in err


# --- the structure of hybrid8.app ----------------------------------------------------------------

def _app_imports():
    """module name -> the hybrid8.app modules it imports (at any depth of its code)."""
    graph = {}
    for path in sorted((ROOT / "app").glob("*.py")):
        name = path.stem
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                if node.module:
                    found.add(node.module.split(".")[0])
                else:
                    found.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("hybrid8.app."):
                found.add(node.module.split(".")[2])
        graph[name] = {m for m in found if (ROOT / "app" / f"{m}.py").exists()} - {name}
    return graph


def _cycles(graph):
    """The import cycles of ``graph`` (depth-first search; each as a list of modules)."""
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    return cycles


def test_no_import_cycle_in_the_application_layer():
    graph = _app_imports()
    assert {"cli", "common", "output", "api", "model"} <= set(graph)
    assert _cycles(graph) == []
    for name, imports in graph.items():            # commands are adapters: nothing imports them
        if name != "cli":
            assert not any(m.startswith("cmd_") for m in imports), (name, imports)


def test_the_cycle_check_finds_a_cycle():
    """The check above can fail: the same graph with one edge from output back to cli."""
    graph = _app_imports()
    graph["output"] = graph["output"] | {"cli"}
    assert any(c[0] == c[-1] and "cli" in c and "output" in c for c in _cycles(graph))


def test_no_module_in_app_or_derive_over_800_lines():
    long = {str(p.relative_to(ROOT)): len(p.read_text().splitlines())
            for folder in ("app", "derive") for p in (ROOT / folder).rglob("*.py")}
    assert {p: n for p, n in long.items() if n > 800} == {}


def test_every_option_of_every_command_has_help_naming_a_unit_or_saying_none():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    units = ("deg", " m", "m)", "rad", " s", "N m", "J", "W", "count", "dimensionless", "no unit",
             "kg", "text", "m^3", "1 ", "DIR", "folder", "file", "CSV", "JSON", "PNG", "stderr")
    missing = []
    for name, command in sub.choices.items():
        for action in command._actions:
            if action.dest in ("help",):
                continue
            text = action.help or ""
            if not text:
                missing.append(f"{name} {action.option_strings or action.dest}: no help")
            elif action.nargs != 0 and not any(u in text for u in units):
                missing.append(f"{name} {action.option_strings or action.dest}: {text!r}")
    assert missing == []


def test_one_colour_per_joint_across_figures(monkeypatch):
    """The plan's angle and rate curves and id's torque curves of joint j share one colour."""
    import matplotlib.colors as colors
    from hybrid8.app import plotting
    from hybrid8.app.trajectory import demo_trajectory
    figures = []
    monkeypatch.setattr(plotting, "_png", lambda fig, plt, dpi=100: figures.append(fig) or b"")
    t, q, dq, ddq = demo_trajectory(n=41)
    plotting.render_plan(t, q, dq, np.zeros((len(t), 3)))
    result = hybrid8.inverse_dynamics_trajectory(None, (t, q, dq, ddq))
    plotting.render_id({"t": t, "tau": result.tau, "power": result.power, "P_total": result.P_total,
                        "E_total": result.E_total, "E_consumed": result.E_consumed,
                        "E_consumed_joint": result.E_consumed_joint})
    plan_fig, id_fig = figures
    seen = {}
    for ax in plan_fig.axes[:2]:
        for line in ax.get_lines():
            if line.get_label() in plotting.JOINT_LABELS:
                seen.setdefault(line.get_label(), set()).add(colors.to_hex(line.get_color()))
    torques = {line.get_label(): colors.to_hex(line.get_color())
               for ax in id_fig.axes[:2] for line in ax.get_lines()}
    assert len(seen) == 8
    for j, name in enumerate(plotting.JOINT_LABELS):
        assert seen[name] == {plotting.JOINT_COLOURS[j]}
        assert torques[plotting.TORQUE_LABELS[j]] == plotting.JOINT_COLOURS[j]
    assert len(set(plotting.JOINT_COLOURS)) == 8


def test_readme_is_short_and_its_links_exist():
    import re
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 300
    for target in re.findall(r"\]\(([^)#]+)\)", readme):
        if not target.startswith("http"):
            assert (ROOT / target).exists(), target


def test_compiled_backend_behind_the_same_interface():
    from hybrid8.app.compiled import CompilerError
    try:
        c = hybrid8.model(None, backend="compiled")
    except CompilerError as error:                      # no C compiler on this machine
        pytest.skip(str(error))
    n = hybrid8.model()
    assert c.backend == "compiled" and c.origin == "compiled" and c.sha256 == n.sha256
    theta = np.radians([[45, 50, 160, 60, 35], [10, 80, 30, -20, 50]])
    assert np.allclose(c.kinematics.serial_fk(theta), n.kinematics.serial_fk(theta), rtol=0, atol=1e-12)
    with pytest.raises(ModelError, match="generated"):
        hybrid8.model(None, backend="compiled", generated="generated")


def test_kinematics_only_entry_then_dynamics_equals_one_derivation(tmp_path, monkeypatch):
    """A kinematics-only cache entry (what a workspace sweep asks for), then both modules (only
    the dynamics derived): the cached sources are byte for byte those of one whole derivation
    (``generate_tree``) of the same robot."""
    from hybrid8.app import model as model_module
    from hybrid8.generator import generate_tree
    from hybrid8.robot import default_robot_text, load_robot
    monkeypatch.setenv("HYBRID8_CACHE", str(tmp_path / "cache"))
    robot = load_robot(text=default_robot_text().replace("L1 = 0.310", "L1 = 0.335"))
    notes = []
    model_module.numpy_modules(robot, note=notes.append, kinds=("kinematics",))
    assert (model_module._entry(robot, ("kinematics",)) / "kinematics.py").is_file()
    monkeypatch.setattr(model_module, "_memory", {})
    model_module.numpy_modules(robot, note=notes.append)
    folder = model_module._entry(robot)
    tree = generate_tree(robot)
    for kind in ("kinematics", "dynamics"):
        assert (folder / f"{kind}.py").read_text(encoding="utf-8") == tree.files[f"python/{kind}.py"], kind

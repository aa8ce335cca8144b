"""Generation: generated/ is what the derivations give; output is deterministic; --out writes
exactly the tree; a geometry change changes the code; names reaching C are validated."""
import os
import re
import subprocess
import sys
from pathlib import Path

from conftest import fresh_environment

from hybrid8.generator import check_tree
from hybrid8.robot import default_robot_text, load_robot

ROOT = Path(__file__).resolve().parents[1]


def run(*args, cwd=ROOT, env=None):
    return subprocess.run([sys.executable, "-m", "hybrid8", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def test_generate_check_is_clean():
    """``generate --check`` derives (no tree cache) and finds the committed tree."""
    result = run("generate", "--check", env=fresh_environment())
    assert result.returncode == 0, result.stderr


def test_output_is_deterministic_across_hash_seeds(tmp_path):
    """Two hash seeds, and one process against two worker processes: the same bytes, and the
    committed tree (both derived: no tree cache)."""
    trees = []
    for seed, jobs in (("1", "1"), ("12345", "2")):
        out = tmp_path / f"seed{seed}"
        env = fresh_environment(PYTHONHASHSEED=seed, HYBRID8_JOBS=jobs)
        result = run("generate", "--out", str(out), "--quiet", env=env)
        assert result.returncode == 0, result.stderr
        trees.append({p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()})
    assert trees[0] == trees[1]
    committed = {p.relative_to(ROOT / "generated").as_posix(): p.read_bytes()
                 for p in sorted((ROOT / "generated").rglob("*")) if p.is_file() and "__pycache__" not in str(p)}
    assert trees[0] == committed
    text = b"".join(trees[0].values()).decode()
    assert str(ROOT) not in text and str(tmp_path) not in text


def test_geometry_change_is_detected(tmp_path):
    mine = tmp_path / "mine.toml"
    mine.write_text(default_robot_text().replace("L1 = 0.310", "L1 = 0.330"))
    result = run("generate", "--check", "--robot", str(mine), "--out", "generated")
    assert result.returncode == 1
    assert "differs" in result.stderr
    out = tmp_path / "mine"
    assert run("generate", "--robot", str(mine), "--out", str(out), "--quiet").returncode == 0
    source = (out / "c" / "h8_robot.c").read_text()
    assert "0.33" in source and "mine.toml" in source


def test_extra_file_is_reported(tmp_path, default_tree):
    tree = default_tree
    for relative, text in tree.files.items():
        (tmp_path / relative).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / relative).write_text(text)
    assert check_tree(tree, tmp_path) == []
    (tmp_path / "c" / "stale.c").write_text("")
    assert check_tree(tree, tmp_path) == [
        "c/stale.c: not produced by the generator (not a hybrid8 file: move it out of the "
        "generated folder)"]


def test_geometry_recipe_writes_beside_and_never_over_another_robot(tmp_path):
    """The README's recipe: `hybrid8 robot > mine.toml`, edit, `hybrid8 generate --robot
    mine.toml` writes ./generated_mine and leaves ./generated (the embedded robot's) alone;
    writing one robot's code over another's is refused unless --force."""
    embedded = tmp_path / "generated"
    assert run("generate", "--quiet", cwd=tmp_path).returncode == 0
    before = {p: p.read_bytes() for p in embedded.rglob("*") if p.is_file()}
    robot = run("robot", cwd=tmp_path).stdout
    (tmp_path / "mine.toml").write_text(robot.replace("L1 = 0.310", "L1 = 0.330"))
    result = run("generate", "--robot", "mine.toml", "--quiet", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "0.33" in (tmp_path / "generated_mine" / "c" / "h8_robot.c").read_text()
    assert {p: p.read_bytes() for p in embedded.rglob("*") if p.is_file()} == before
    refused = run("generate", "--robot", "mine.toml", "--out", "generated", "--quiet", cwd=tmp_path)
    assert refused.returncode == 2 and "--force" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1 and "Traceback" not in refused.stderr
    assert {p: p.read_bytes() for p in embedded.rglob("*") if p.is_file()} == before
    forced = run("generate", "--robot", "mine.toml", "--out", "generated", "--force", "--quiet",
                 cwd=tmp_path)
    assert forced.returncode == 0 and "0.33" in (embedded / "c" / "h8_robot.c").read_text()
    # an edited version of the same robot file is regenerated in place
    (tmp_path / "mine.toml").write_text(robot.replace("L1 = 0.310", "L1 = 0.340"))
    again = run("generate", "--robot", "mine.toml", "--quiet", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert "0.34" in (tmp_path / "generated_mine" / "c" / "h8_robot.c").read_text()


def test_files_hybrid8_did_not_write_are_not_overwritten(tmp_path):
    out = tmp_path / "out"
    (out / "c").mkdir(parents=True)
    (out / "c" / "h8_robot.h").write_text("my own header\n")
    result = run("generate", "--out", str(out), "--quiet")
    assert result.returncode == 2 and "not generated by hybrid8" in result.stderr
    assert (out / "c" / "h8_robot.h").read_text() == "my own header\n"
    assert not (out / "c" / "h8_robot.c").exists()


def test_new_prefix_removes_the_stale_files_of_the_old_one(tmp_path):
    out = tmp_path / "out"
    assert run("generate", "--out", str(out), "--quiet").returncode == 0
    assert run("generate", "--out", str(out), "--prefix", "arm_", "--quiet").returncode == 0
    names = sorted(p.name for p in (out / "c").iterdir())
    assert "arm_robot.h" in names and not any(n.startswith("h8_") for n in names)


def test_prefix_changes_every_public_symbol(tmp_path):
    """Every C identifier and macro carries the prefix (functions, types, statuses, tolerances,
    the internal math macros): no h8_ or H8_ is left in any C file."""
    out = tmp_path / "arm"
    assert run("generate", "--out", str(out), "--prefix", "arm_", "--quiet").returncode == 0
    files = {p.relative_to(out).as_posix(): p.read_text() for p in out.rglob("*") if p.is_file()}
    header = files["c/arm_robot.h"]
    assert "int arm_serial_fk(" in header and "ARM_E_SINGULAR" in header
    source = files["c/arm_robot.c"]
    assert "ARM_SQRT_TOL" in source and "ARM_TINY" in source and "arm_sincos_n(" in source
    for path, text in files.items():
        if path.startswith("c/"):
            assert not re.search(r"\b(h8|H8)_", text), (path, re.search(r".*\b(h8|H8)_.*", text)[0])


def test_tree_cache_reuses_intact_entries_and_derives_the_rest(tmp_path, monkeypatch):
    """The opt-in tree cache of ``generate``: an intact entry is returned without deriving, a
    damaged one (its files changed) or another robot is derived, and unset, every call
    derives."""
    from hybrid8.app.tree_cache import cached_tree
    from hybrid8.generator import GeneratedTree
    calls = []

    def derive(text):
        calls.append(text)
        return GeneratedTree({"c/x.c": text}, {"f": {"mul": 1}}, {"derive": 0.1})
    robot, other = load_robot(), load_robot(prefix="arm_")
    monkeypatch.setenv("HYBRID8_TREE_CACHE", str(tmp_path))
    assert cached_tree(robot, lambda: derive("one")).files == {"c/x.c": "one"}
    assert cached_tree(robot, lambda: derive("two")).files == {"c/x.c": "one"}
    assert cached_tree(other, lambda: derive("three")).files == {"c/x.c": "three"}
    assert calls == ["one", "three"]
    (entry,) = [p for p in tmp_path.glob("*.json") if '"one"' in p.read_text()]
    entry.write_text(entry.read_text().replace('"one"', '"forged"'))
    assert cached_tree(robot, lambda: derive("four")).files == {"c/x.c": "four"}
    monkeypatch.delenv("HYBRID8_TREE_CACHE")
    assert cached_tree(robot, lambda: derive("five")).files == {"c/x.c": "five"}
    assert calls == ["one", "three", "four", "five"]

"""Generation: generated/ is what the derivations give; output is deterministic; --out writes
exactly the tree; a geometry change changes the code; names reaching C are validated."""
import os
import subprocess
import sys
from pathlib import Path

from derive.generator import check_tree, generate_tree
from derive.robot import default_robot_text, load_robot

ROOT = Path(__file__).resolve().parents[1]


def run(*args, cwd=ROOT, env=None):
    return subprocess.run([sys.executable, "-m", "derive.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def test_generate_check_is_clean():
    result = run("generate", "--check")
    assert result.returncode == 0, result.stderr


def test_output_is_deterministic_across_hash_seeds(tmp_path):
    trees = []
    for seed in ("1", "12345"):
        out = tmp_path / f"seed{seed}"
        env = dict(os.environ, PYTHONHASHSEED=seed)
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
    result = run("generate", "--check", "--robot", str(mine))
    assert result.returncode == 1
    assert "differs" in result.stderr
    tree = generate_tree(load_robot(mine))
    assert "0.33" in tree.files["c/h8_robot.c"] and "mine.toml" in tree.files["c/h8_robot.c"]


def test_extra_file_is_reported(tmp_path):
    tree = generate_tree(load_robot())
    for relative, text in tree.files.items():
        (tmp_path / relative).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / relative).write_text(text)
    assert check_tree(tree, tmp_path) == []
    (tmp_path / "c" / "stale.c").write_text("")
    assert check_tree(tree, tmp_path) == ["c/stale.c: not produced by the generator"]


def test_prefix_changes_every_public_symbol():
    tree = generate_tree(load_robot(prefix="arm_"))
    header = tree.files["c/arm_robot.h"]
    assert "int arm_serial_fk(" in header and "h8_" not in header.replace("H8_", "")

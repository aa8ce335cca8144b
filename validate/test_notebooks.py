"""Every derivation notebook (``notebooks/*.py``, jupytext percent format) executes without error.

Each script is converted with jupytext and run cell by cell by nbclient in a fresh kernel. The
kernel is always the interpreter running the tests, the one where the project is installed.
A kernel spec named ``python3`` that points at ``sys.executable`` is written to a temporary
``JUPYTER_PATH`` directory, which takes precedence over user and system kernel specs. So the
test needs nothing beyond ``pip install -e '.[test]'``: no ``ipykernel install``, and no stale
user-level ``python3`` kernel pointing at another Python.
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

jupytext = pytest.importorskip("jupytext")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
SCRIPTS = sorted(p for p in NOTEBOOKS.glob("*.py") if not p.name.startswith("_"))
KERNEL = "python3"


@pytest.fixture(scope="module")
def kernel_env(tmp_path_factory):
    """Environment in which the kernel named ``python3`` is this interpreter."""
    jupyter_path = tmp_path_factory.mktemp("jupyter")
    spec_dir = jupyter_path / "kernels" / KERNEL
    spec_dir.mkdir(parents=True)
    spec = {"argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
            "display_name": f"Python 3 ({sys.executable})", "language": "python",
            "metadata": {"debugger": False}}
    (spec_dir / "kernel.json").write_text(json.dumps(spec, indent=1), encoding="utf-8")
    saved = {k: os.environ.get(k) for k in ("JUPYTER_PATH", "MPLBACKEND", "PYTHONPATH")}
    os.environ["JUPYTER_PATH"] = os.pathsep.join(
        [str(jupyter_path)] + ([saved["JUPYTER_PATH"]] if saved["JUPYTER_PATH"] else []))
    os.environ["MPLBACKEND"] = "Agg"
    # The project is installed editable; the repository root on the path also covers a plain
    # checkout (derive/ and generated/ importable from the kernel started in notebooks/).
    os.environ["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT)] + ([saved["PYTHONPATH"]] if saved["PYTHONPATH"] else []))
    yield
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


def test_notebooks_exist():
    assert SCRIPTS, f"no notebooks found in {NOTEBOOKS}"


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_notebook_executes(script, kernel_env):
    nb = jupytext.read(script)
    assert nb.cells, f"{script.name}: no cells"
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert not cell.get("outputs"), f"{script.name}: stored outputs"
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name=KERNEL,
                                     resources={"metadata": {"path": str(NOTEBOOKS)}})
    try:
        client.execute()
    except nbclient.exceptions.CellExecutionError as error:   # names the cell and the traceback
        pytest.fail(f"{script.name} failed:\n{error}", pytrace=False)
    errors = [out for cell in nb.cells if cell.cell_type == "code"
              for out in cell.get("outputs", []) if out.get("output_type") == "error"]
    assert not errors, f"{script.name}: {errors[0].get('ename')}: {errors[0].get('evalue')}"

"""``hybrid8 sweep``: the spec's checks, the grid and the Latin hypercube, and the README's 2 x 2
sweep (L1 and b, validate/data/sweep_l1_b.toml) on Dask: on a local cluster of 2 workers its
rows equal ``hybrid8 workspace --robot`` of each geometry's robot file; ``--resume`` computes
nothing; a worker killed mid-sweep loses no row; a ``dask scheduler`` and a ``dask worker``
started here give the same rows.

Deriving a robot takes 10-40 s on this machine, so every test shares one cache folder
(``HYBRID8_CACHE``, session-wide): each of the four geometries is derived once in the whole run.
"""
from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")
pytest.importorskip("tomli_w")

from conftest import environment_variable  # noqa: E402

from hybrid8.app import cli  # noqa: E402
from hybrid8.app.sweep import (SweepError, geometries, load_spec, pareto_front,  # noqa: E402
                               read_results, sweep)
from hybrid8.robot import default_robot_text  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "validate" / "data" / "sweep_l1_b.toml"
WORKSPACE_COLUMNS = ("platform_m3", "arm_m3", "hybrid_m3", "singular_fraction")
GRID = {(L1, b) for L1 in (0.28, 0.34) for b in (1.0, 1.08)}


@pytest.fixture(scope="session")
def sweep_cache(tmp_path_factory):
    """One NumPy cache folder for every test of the session (set before any cluster starts,
    so that the workers inherit it)."""
    folder = tmp_path_factory.mktemp("hybrid8-sweep-cache")
    with environment_variable("HYBRID8_CACHE", str(folder)):
        yield folder


def run(capsys, *args):
    """``hybrid8 ARGS`` in this process: (exit status, stdout, stderr)."""
    capsys.readouterr()
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def rows(path) -> list:
    """RESULTS as dicts, sorted by (base, L1, b), without the timing."""
    out = read_results(path).to_pylist()
    for row in out:
        row.pop("seconds")
        row.pop("model_origin")
    return sorted(out, key=lambda r: (not r["base"], r["serial.L1"], r["parallel.b"]))


@pytest.fixture(scope="module")
def first_sweep(sweep_cache, tmp_path_factory):
    """The README's sweep with --workers 2 on a local cluster (derives the four geometries)."""
    folder = tmp_path_factory.mktemp("sweep")
    out = folder / "l1_b.parquet"
    start = time.perf_counter()
    code = cli.main(["sweep", str(SPEC), "-o", str(out), "--workers", "2", "--plot",
                     str(folder / "pareto.png"), "--json", "--quiet"])
    assert code == 0
    return {"out": out, "folder": folder, "seconds": time.perf_counter() - start, "cache": sweep_cache,
            "table": read_results(out)}


# --- the spec ---------------------------------------------------------------------------------

def spec_file(tmp_path, text: str) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return path


GOOD_VARY = '[[vary]]\nkey = "serial.L1"\nvalues = [0.3]\n'
GOOD_OBJECTIVES = '[objectives]\nworkspace = true\n'
BAD_SPECS = [
    ('[sweep]\nrobots = "x.toml"\n' + GOOD_VARY + GOOD_OBJECTIVES, "[sweep] robots: unknown key"),
    ('[sweep]\nrobot = "missing.toml"\n' + GOOD_VARY + GOOD_OBJECTIVES, "[sweep] robot:"),
    (GOOD_OBJECTIVES, "[[vary]]: missing"),
    ('[[vary]]\nkey = "serial.L9"\nvalues = [0.3]\n' + GOOD_OBJECTIVES,
     "[vary #1] key: 'serial.L9': [serial] has no key 'L9'"),
    ('[[vary]]\nkey = "parallel.beta"\nvalues = [1.0]\n' + GOOD_OBJECTIVES,
     "[vary #1] key: 'parallel.beta' is a list"),
    ('[[vary]]\nkey = "parallel.phi_limits.3.0"\nvalues = [1.0]\n' + GOOD_OBJECTIVES,
     "[vary #1] key: 'parallel.phi_limits.3.0': parallel.phi_limits has no entry '3'"),
    ('[[vary]]\nkey = "serial.link.5.mass"\nvalues = [1.0]\n' + GOOD_OBJECTIVES,
     "[vary #1] key: 'serial.link.5.mass': a link key is serial.link.I.NAME"),
    ('[[vary]]\nkey = "robot.name"\nvalues = [1.0]\n' + GOOD_OBJECTIVES, "is text, not a geometry"),
    ('[[vary]]\nkey = "serial.L1"\nrange = [0.3, 0.2]\ncount = 2\n' + GOOD_OBJECTIVES,
     "[vary #1] range: must be [lo, hi]"),
    ('[[vary]]\nkey = "serial.L1"\nrange = [0.2, 0.3]\n' + GOOD_OBJECTIVES, "[vary #1] count:"),
    ('[[vary]]\nkey = "serial.L1"\nvalues = [0.3, 0.3]\n' + GOOD_OBJECTIVES, "holds a value twice"),
    ('[[vary]]\nkey = "serial.L1"\nvalues = [0.3]\nstep = 1\n' + GOOD_OBJECTIVES,
     "[vary #1] step: unknown key"),
    (GOOD_VARY + GOOD_VARY + GOOD_OBJECTIVES, "[vary #2] key: 'serial.L1' is varied twice"),
    ('[sweep]\nsamples = 4\n' + GOOD_VARY + GOOD_OBJECTIVES, "[vary #1] values: a Latin hypercube"),
    ('[sweep]\nseed = 4\n' + GOOD_VARY + GOOD_OBJECTIVES, "[sweep] seed: only with samples"),
    (GOOD_VARY, "[objectives]: missing"),
    (GOOD_VARY + '[objectives]\nworkspace = false\n', "[objectives]: none chosen"),
    (GOOD_VARY + '[objectives]\nworkspace = true\nresolution = 5.0\n',
     "[objectives] resolution: must be a length"),
    (GOOD_VARY + '[objectives]\nenergy = "nowhere.toml"\n', "[objectives] energy: cannot read"),
    (GOOD_VARY + GOOD_OBJECTIVES + '[extra]\n', "[extra]: unknown table"),
]


@pytest.mark.parametrize("text, message", BAD_SPECS, ids=[m for _, m in BAD_SPECS])
def test_a_bad_spec_is_one_line_naming_its_key(tmp_path, text, message):
    with pytest.raises(SweepError) as error:
        load_spec(spec_file(tmp_path, text))
    assert message in str(error.value) and "\n" not in str(error.value)


def test_the_command_refuses_in_one_line_before_any_work(tmp_path, capsys):
    bad = spec_file(tmp_path, GOOD_VARY)
    code, out, err = run(capsys, "sweep", bad, "-o", tmp_path / "r")
    assert code == 2 and "[objectives]: missing" in err and err.count("\n") == 1
    code, _, err = run(capsys, "sweep", SPEC, "-o", tmp_path / "r", "--workers", "0")
    assert code == 2 and "--workers: must be an integer" in err
    code, _, err = run(capsys, "sweep", SPEC, "-o", tmp_path / "r", "--pareto", "hybrid_m3", "x")
    assert code == 2 and "--pareto: 'x' is not an objective column" in err
    code, _, err = run(capsys, "sweep", SPEC, "-o", tmp_path / "r", "--workers", "2",
                       "--scheduler", "tcp://127.0.0.1:1")
    assert code == 2 and "exclude each other" in err
    with pytest.raises(SweepError, match="exclude each other"):
        sweep(SPEC, tmp_path / "r", workers=2, scheduler="tcp://127.0.0.1:1")
    code, _, err = run(capsys, "sweep", SPEC, "-o", SPEC.parent)      # the spec lies inside it
    assert code == 2 and "lies inside it" in err
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("x")
    code, _, err = run(capsys, "sweep", SPEC, "-o", tmp_path / "mine")
    assert code == 2 and "did not write" in err
    assert not (tmp_path / "r").exists()


def test_grid_is_the_product_and_keys_land_in_the_robot_file(tmp_path):
    from hybrid8.app.sweep import robot_text
    spec = load_spec(SPEC)
    grid = geometries(spec)
    assert {(g["serial.L1"], g["parallel.b"]) for g in grid} == GRID and len(grid) == 4
    path = spec_file(tmp_path, '[[vary]]\nkey = "parallel.phi_limits.1.0"\nvalues = [-50.0]\n'
                     '[[vary]]\nkey = "serial.link.2.mass"\nvalues = [2.5]\n' + GOOD_OBJECTIVES)
    spec = load_spec(path)
    data = tomllib.loads(robot_text(spec, geometries(spec)[0]))
    base = tomllib.loads(default_robot_text())
    assert data["parallel"]["phi_limits"][1] == [-50.0, 150.0]     # leg 2's lower limit only
    assert data["serial"]["link"][2]["mass"] == 2.5                # link 3 (index 2)
    base["parallel"]["phi_limits"][1][0] = -50.0
    base["serial"]["link"][2]["mass"] = 2.5
    assert data == base                                            # nothing else changed


def test_latin_hypercube_puts_one_sample_in_each_stratum(tmp_path):
    path = spec_file(tmp_path, '[sweep]\nsamples = 7\nseed = 3\n'
                     '[[vary]]\nkey = "serial.L1"\nrange = [0.2, 0.4]\n'
                     '[[vary]]\nkey = "parallel.b"\nrange = [1.0, 1.1]\n' + GOOD_OBJECTIVES)
    spec = load_spec(path)
    points = geometries(spec)
    assert points == geometries(spec)                              # seeded
    for key, (lo, hi) in (("serial.L1", (0.2, 0.4)), ("parallel.b", (1.0, 1.1))):
        strata = sorted(int((p[key] - lo) / (hi - lo) * 7) for p in points)
        assert strata == list(range(7))
    other = load_spec(spec_file(tmp_path, path.read_text().replace("seed = 3", "seed = 4")))
    assert geometries(other) != points


def test_pareto_front_is_the_set_of_non_dominated_rows():
    import pyarrow as pa
    rng = np.random.default_rng(5)
    a, b = rng.random(60), rng.random(60)
    a[7], b[7] = a[3], b[3]                                        # a tie: both are kept or not
    status = ["ok"] * 58 + ["refused", "ok"]
    table = pa.table({"hybrid_m3": a, "singular_fraction": b, "status": status})
    front = set(pareto_front(table, "hybrid_m3", "singular_fraction"))
    ok = [i for i in range(60) if status[i] == "ok"]
    # hybrid_m3 larger is better, singular_fraction smaller: brute force over all pairs
    dominated = {i for i in ok for j in ok
                 if a[j] >= a[i] and b[j] <= b[i] and (a[j] > a[i] or b[j] < b[i])}
    expected = set(ok) - dominated
    assert front - {7, 3} == expected - {7, 3} and len(front & {3, 7}) <= 1


# --- the README's 2 x 2 sweep -----------------------------------------------------------------

def test_rows_equal_hybrid8_workspace_of_each_geometry(first_sweep, tmp_path, capsys):
    table = first_sweep["table"].to_pylist()
    assert len(table) == 5 and all(r["status"] == "ok" for r in table)
    geometries_seen = {(r["serial.L1"], r["parallel.b"]) for r in table if not r["base"]}
    assert geometries_seen == GRID
    base = [r for r in table if r["base"]]
    assert len(base) == 1 and base[0]["model_origin"] == "embedded"
    assert base[0]["sha256"] == hashlib.sha256(default_robot_text().encode()).hexdigest()
    # derived once each, in this run (the session's cache was empty), the kinematics alone
    assert sorted(r["model_origin"] for r in table if not r["base"]) == ["built"] * 4
    numpy_cache = first_sweep["cache"] / "numpy"
    assert len(list((numpy_cache / "kinematics").glob("paper-*"))) == 4
    assert list(numpy_cache.glob("paper-*")) == []
    for i, row in enumerate(table):
        robot = tmp_path / f"geometry_{i}.toml"
        robot.write_text(row["robot_toml"])
        assert hashlib.sha256(robot.read_bytes()).hexdigest() == row["sha256"]
        data = tomllib.loads(row["robot_toml"])
        assert (data["serial"]["L1"], data["parallel"]["b"]) == (row["serial.L1"], row["parallel.b"])
        args = [] if row["base"] else ["--robot", robot]
        code, out, err = run(capsys, "workspace", *args, "--resolution", "0.15", "--json", "--quiet")
        assert code == 0, err
        expected = json.loads(out)
        for name in WORKSPACE_COLUMNS:
            assert row[name] == expected[name], (row["sha256"], name)
    png = (first_sweep["folder"] / "pareto.png").read_bytes()
    assert png.startswith(b"\x89PNG")


def test_resume_computes_nothing(first_sweep, capsys):
    out = first_sweep["out"]
    parts = {p.name: p.stat().st_mtime_ns for p in out.glob("part-*.parquet")}
    assert len(parts) == 5
    code, stdout, err = run(capsys, "sweep", SPEC, "-o", out, "--resume", "--json", "--quiet")
    assert code == 0, err
    summary = json.loads(stdout)
    assert summary["computed"] == 0 and summary["skipped"] == 5 and summary["workers"] == 0
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("part-*.parquet")} == parts
    code, _, err = run(capsys, "sweep", SPEC, "-o", out, "--quiet")       # without --resume
    assert code == 2 and "--resume" in err


def test_resume_recomputes_only_the_missing_rows(first_sweep, tmp_path, capsys):
    import shutil
    out = tmp_path / "partial.parquet"
    shutil.copytree(first_sweep["out"], out)
    victim = sorted(out.glob("part-*.parquet"))[0]
    victim.unlink()                                   # as if the run had been killed before it
    code, stdout, err = run(capsys, "sweep", SPEC, "-o", out, "--resume", "--workers", "1",
                            "--json", "--quiet")
    assert code == 0, err
    summary = json.loads(stdout)
    assert summary["computed"] == 1 and summary["skipped"] == 4
    assert rows(out) == rows(first_sweep["out"])


@pytest.fixture(scope="module")
def local_cluster(sweep_cache):
    from distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    client = Client(cluster)
    yield cluster, client
    client.close()
    cluster.close()


def test_a_worker_killed_mid_sweep_loses_no_row(first_sweep, local_cluster, tmp_path):
    cluster, client = local_cluster
    killed = []

    def kill_a_busy_worker(row):
        if killed:
            return
        busy = {w: keys for w, keys in client.processing().items() if keys}
        assert busy, "no geometry in flight after the first row"
        worker = sorted(busy)[0]
        pid = client.run(os.getpid, workers=[worker])[worker]
        os.kill(pid, signal.SIGKILL)
        killed.append((worker, len(busy[worker])))

    out = tmp_path / "killed.parquet"
    result = sweep(SPEC, out, scheduler=cluster.scheduler_address, on_row=kill_a_busy_worker)
    assert killed and killed[0][1] >= 1               # it had a geometry in flight
    assert result.computed == 5 and result.ok == 5
    assert rows(out) == rows(first_sweep["out"])


def test_a_refused_geometry_has_the_refusal_as_its_status(local_cluster, tmp_path, capsys):
    cluster, _ = local_cluster
    spec = spec_file(tmp_path, '[[vary]]\nkey = "parallel.r"\nvalues = [5.0]\n' + GOOD_OBJECTIVES
                     + "resolution = 0.15\n")
    out = tmp_path / "refused.parquet"
    result = sweep(spec, out, scheduler=cluster.scheduler_address)
    assert (result.ok, result.refused) == (1, 1)
    row = next(r for r in read_results(out).to_pylist() if not r["base"])
    assert row["platform_m3"] is None and row["model_origin"] is None
    robot = tmp_path / "refused.toml"
    robot.write_text(row["robot_toml"])
    code, _, err = run(capsys, "workspace", "--robot", robot, "--quiet")
    assert code == 2 and row["status"] in err and "cannot assemble" in row["status"]


def test_a_dask_scheduler_and_worker_give_the_same_rows(first_sweep, tmp_path, capsys):
    dask = Path(sys.executable).with_name("dask")
    if not dask.exists():
        pytest.skip("the dask command is not installed beside this Python")
    address_file = tmp_path / "scheduler.json"
    env = dict(os.environ)
    started = []
    try:
        started.append(subprocess.Popen(
            [str(dask), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(address_file)], env=env, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL))
        started.append(subprocess.Popen(
            [str(dask), "worker", "--scheduler-file", str(address_file), "--nthreads", "1",
             "--nworkers", "1", "--no-nanny", "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL))
        deadline, address = time.monotonic() + 60, None
        while address is None and time.monotonic() < deadline:
            try:
                address = json.loads(address_file.read_text())["address"]
            except (OSError, ValueError, KeyError):      # not written yet, or half written
                time.sleep(0.2)
        assert address is not None, "the dask scheduler did not start"
        out = tmp_path / "remote.parquet"
        code, stdout, err = run(capsys, "sweep", SPEC, "-o", out, "--scheduler", address,
                                "--json", "--quiet")
        assert code == 0, err
        assert json.loads(stdout)["scheduler"] == address
        assert rows(out) == rows(first_sweep["out"])
    finally:
        for process in reversed(started):
            process.terminate()
        for process in reversed(started):
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()

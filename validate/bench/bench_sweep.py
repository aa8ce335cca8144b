"""Geometries per minute of ``hybrid8 sweep``, run on demand (not part of the test suite):

    python3 validate/bench/bench_sweep.py [--workers 1 2] [--spec validate/data/sweep_l1_b.toml]

For each worker count, runs the sweep (the README's 2 x 2 sweep by default, the base robot
included: 5 geometries, 4 of them derived) into a new results folder with an empty derivation
cache (``HYBRID8_CACHE`` a new temporary folder), so that every run pays every derivation, as a
sweep of new geometries does. Prints one Markdown row per worker count: geometries, wall clock
of the evaluation (s, cluster start excluded: :attr:`SweepResult.seconds`), geometries per
minute, the machine's load average before the run. docs/sweep.md quotes the figures.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def one_run(spec: Path, workers: int) -> dict:
    """One cold sweep in a child process (its own cache folder and results folder)."""
    with tempfile.TemporaryDirectory(prefix="hybrid8-bench-sweep-") as folder:
        code = ("import json, sys; from hybrid8.app.sweep import sweep; "
                f"r = sweep({str(spec)!r}, {str(Path(folder) / 'results')!r}, workers={workers}); "
                "print(json.dumps(r.as_json()))")
        env = dict(os.environ, HYBRID8_CACHE=str(Path(folder) / "cache"))
        load = os.getloadavg()[0]
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, check=True, timeout=3600)
        import json
        result = json.loads(done.stdout.strip().splitlines()[-1])
        result["load"] = load
        return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--spec", type=Path, default=ROOT / "validate" / "data" / "sweep_l1_b.toml")
    args = parser.parse_args()
    print(f"spec {args.spec.name}, {os.cpu_count()} cores")
    print("| workers | geometries | seconds | geometries per minute | load average before |")
    print("|---|---|---|---|---|")
    for workers in args.workers:
        r = one_run(args.spec, workers)
        print(f"| {workers} | {r['computed']} | {r['seconds']:.1f} | {r['per_minute']:.2f} | "
              f"{r['load']:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

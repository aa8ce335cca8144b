"""``hybrid8 sweep SPEC.toml -o RESULTS.parquet [--workers N] [--scheduler ADDRESS] [--resume]
[--plot PARETO.png] [--pareto X Y] [--json] [--quiet]``: the adapter of
:func:`hybrid8.app.sweep.sweep` (the spec and the results: :mod:`hybrid8.app.sweep`,
docs/sweep.md)."""
from __future__ import annotations

import json
import sys

from .common import UsageError
from .output import COMMITTED, Outputs
from .plotting import render_pareto, require_matplotlib
from .sweep import (OBJECTIVES, check_workers, load_spec, objective_columns, pareto_front,
                    read_results, sweep)

__all__ = ["add_parsers", "cmd_sweep"]


def _pareto_axes(args, spec) -> tuple:
    """The two objective columns of the front: --pareto, else hybrid_m3 against the energy
    saving (or the first two columns of the chosen objectives)."""
    columns = list(objective_columns(spec.objectives))
    if args.pareto is not None:
        for name in args.pareto:
            if name not in columns:
                raise UsageError(f"sweep: --pareto: {name!r} is not an objective column of this "
                                 f"spec (its columns: {', '.join(columns)})")
        if args.pareto[0] == args.pareto[1]:
            raise UsageError("sweep: --pareto: give two different columns")
        return tuple(args.pareto)
    if "energy" in spec.objectives and "workspace" in spec.objectives:
        return "hybrid_m3", "saving_percent"
    if "workspace" in spec.objectives:
        return "hybrid_m3", "singular_fraction"
    return "saving_percent", "hybrid_J"


def front_table(table, front, keys, axes) -> str:
    """The front's geometries as text: the varied keys, the two objectives, the SHA-256 prefix."""
    names = list(keys) + list(axes)
    lines = ["  ".join(f"{n:>14s}" for n in names) + "  sha256"]
    for i in front:
        values = [table.column(n)[i].as_py() for n in names]
        base = "  (base robot)" if table.column("base")[i].as_py() else ""
        lines.append("  ".join(f"{v:14.6g}" if v is not None else f"{'-':>14s}" for v in values)
                     + f"  {table.column('sha256')[i].as_py()[:12]}{base}")
    return "\n".join(lines)


def cmd_sweep(args) -> int:
    spec = load_spec(args.spec)
    outputs = Outputs("sweep", inputs={"sweep spec": args.spec, "base robot": spec.robot_file,
                                       "energy scenario": spec.energy})
    outputs.file("--plot", args.plot)
    if args.workers is not None and args.scheduler is not None:
        raise UsageError("sweep: --workers and --scheduler exclude each other (a scheduler's "
                         "workers are its own)")
    check_workers(args.workers)
    axes = _pareto_axes(args, spec)
    if args.plot is not None:
        require_matplotlib("--plot")
    live = sys.stderr.isatty()

    def say(message, transient=False):
        if args.quiet or (transient and not live):
            return
        print(f"{message:<60s}", end="\r" if transient else "\n", file=sys.stderr, flush=True)

    def written(row):
        """An interrupt from now on is reported as after complete output files (the rows)."""
        if "sweep" not in COMMITTED:
            COMMITTED.append("sweep")

    result = sweep(spec, args.output, workers=args.workers, scheduler=args.scheduler,
                   resume=args.resume, progress=say, on_row=written)
    table = read_results(args.output)
    front = pareto_front(table, *axes)
    if args.plot is not None:
        outputs.put("--plot", render_pareto(table, front, list(spec.keys), axes))
        with outputs:
            outputs.commit()
        say(f"sweep: wrote {args.plot}")
    if args.json:
        print(json.dumps(dict(result.as_json(), pareto=axes,
                              front=[table.column("sha256")[i].as_py() for i in front]), indent=2))
        return 0
    rate = f", {result.per_minute:.1f} geometries/min" if result.per_minute else ""
    print(f"sweep {spec.source}: {result.geometries} geometries (the base robot included); "
          f"computed {result.computed} ({result.ok} ok, {result.refused} refused) in "
          f"{result.seconds:.1f} s on {result.workers} workers{rate}; {result.skipped} already "
          f"in {args.output}")
    for status, n in sorted(result.statuses.items()):
        if status != "ok":
            print(f"  refused x{n}: {status}")
    print(f"Pareto front of {axes[0]} and {axes[1]} ({len(front)} geometries):")
    print(front_table(table, front, spec.keys, axes))
    return 0


def _workers(value):
    try:
        return int(value)
    except ValueError:
        raise UsageError(f"sweep: --workers: {value!r} is not an integer") from None


def add_parsers(sub, with_robot) -> None:
    """Register ``hybrid8 sweep``."""
    columns = ", ".join(objective_columns(OBJECTIVES))
    p = sub.add_parser("sweep", help="a design sweep over robot files on Dask (workspace, energy), "
                       "results in Parquet, the Pareto front")
    p.add_argument("spec", metavar="SPEC.toml", help="sweep spec TOML file: [sweep] robot, [[vary]] key "
                   "with values or range + count, [objectives] (docs/sweep.md)")
    p.add_argument("-o", "--output", required=True, metavar="RESULTS.parquet",
                   help="results folder (a Parquet dataset, one file per geometry, written as "
                        "each geometry finishes)")
    p.add_argument("--workers", type=_workers, metavar="N",
                   help="worker processes of the local Dask cluster (count; default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="the address (text) of an existing dask.distributed scheduler, e.g. "
                        "tcp://host:8786")
    p.add_argument("--resume", action="store_true",
                   help="continue RESULTS: skip every geometry already there with status ok")
    p.add_argument("--plot", metavar="PARETO.png",
                   help="write a PNG of the Pareto front of two objectives, the base robot marked, "
                        "and its table")
    p.add_argument("--pareto", nargs=2, metavar=("X", "Y"),
                   help=f"the two objective columns (text) of the front (of: {columns}; default "
                        "hybrid_m3 and saving_percent, or singular_fraction without energy)")
    p.add_argument("--json", action="store_true", help="print the run's summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(run=cmd_sweep)

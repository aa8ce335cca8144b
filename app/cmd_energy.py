"""``hybrid8 energy SCENARIO.toml [--json] [--save DIR] [--plot FIG.png] [--no-sensitivity]
[--robot FILE]``: the adapter of :func:`hybrid8.energy` (the process and the measure:
:mod:`hybrid8.app.energy`, docs/tasks.md)."""
from __future__ import annotations

import json

from .api import energy
from .common import say
from .energy import energy_table, robot_texts, save_files, with_hybrid_robot
from .energy_scenario import MAX_SAMPLES, check_comparator, check_size, load_scenario
from .output import Outputs
from .plotting import render_energy, require_matplotlib

__all__ = ["add_parsers", "cmd_energy"]


def cmd_energy(args) -> int:
    scenario = load_scenario(args.scenario)
    if args.robot is not None:
        scenario = with_hybrid_robot(scenario, args.robot)
    outputs = Outputs("energy", inputs={"scenario": args.scenario,
                                        "hybrid robot": scenario.hybrid_robot,
                                        "serial robot": scenario.serial_robot})
    outputs.folder("--save", args.save)
    outputs.file("--plot", args.plot)
    if args.plot is not None:
        require_matplotlib("--plot")
    note = say("energy")
    check_size(scenario, not args.no_sensitivity, args.max_samples)
    check_comparator(scenario)
    texts = robot_texts(scenario)
    result = energy(scenario, sensitivity=not args.no_sensitivity, progress=note,
                    max_samples=args.max_samples)
    data = result.as_json()
    if args.save:
        outputs.put_folder("--save", save_files(result.run, texts, data))
    if args.plot:
        outputs.put("--plot", render_energy(data))
    with outputs:
        outputs.commit()
    if args.save:
        note(f"wrote {args.save}/hybrid and {args.save}/serial (robot.toml, step_NN.csv)")
    print(json.dumps(data, indent=2) if args.json else energy_table(data))
    return 0


def add_parsers(sub, with_robot) -> None:
    """Register ``hybrid8 energy``."""
    p = with_robot(sub.add_parser("energy", help="the energy of a welding process: "
                                  "hybrid against a serial comparator (paper Table III)"))
    p.add_argument("scenario", metavar="SCENARIO.toml",
                   help="process file (points m, sample_time s, weld_speed m/s, transfer_time s), "
                        "e.g. validate/data/welding_process.toml")
    p.add_argument("--json", action="store_true", help="JSON instead of the table (energies J)")
    p.add_argument("--save", metavar="DIR", help="write DIR/{hybrid,serial}/robot.toml and "
                   "step_NN.csv (hybrid8 id input: rad, rad/s, rad/s^2); DIR is replaced as a whole")
    p.add_argument("--plot", metavar="FIG.png", help="bar chart of the energy per step (J)")
    p.add_argument("--no-sensitivity", action="store_true", help="skip the sensitivity table")
    p.add_argument("--max-samples", type=int, default=MAX_SAMPLES, metavar="N",
                   help=f"the most trajectory samples accepted (count; default {MAX_SAMPLES:.0e}), "
                        "estimated from the scenario before any work")
    p.set_defaults(run=cmd_energy)

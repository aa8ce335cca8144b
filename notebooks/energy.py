# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # The robot's job: a welding process, its energy, and the paper's claims
#
# The paper (Mohammadipanah & Zohoor, §VI, Fig. 12, Table III) claims three things for the 8-DOF
# hybrid: a wide workspace, a workspace without singularities, and about 46 % less actuating
# energy than a traditional serial robot on an 11-step arc-welding process. Its trajectory,
# masses and serial robot are not published. This notebook therefore rebuilds the comparison
# on a documented scenario of our own (`validate/data/welding_process.toml`, explained in
# `docs/energy.md`). It plans the process with `hybrid8 plan`'s strategies
# (`hybrid8.app.plan`), computes the energies with `hybrid8 id`'s dynamics
# (`hybrid8.app.energy`), maps the workspaces (`hybrid8.app.workspace`), and ends with a verdict
# on each claim. Every number comes from the generated NumPy code. `validate/test_energy.py`
# recomputes the energies independently (Pinocchio and a Newton–Euler model of the parallel
# robot).
#
# The consumed energy is the paper's measure as `hybrid8 id` defines it: the integral of
# $\sum_i \max(P_i, 0)$, with $P_i$ = torque × joint rate. Braking energy is lost, and there is
# no friction or motor loss. Beside it, the drive model of `hybrid8.app.drives` charges each
# motor $P_e = \tau_m\omega_m + R(\tau_m/k_t)^2$ with $\omega_m = G\omega$ and
# $\tau_m = \tau/G + b\,\omega_m + c\,\mathrm{sign}(\omega_m)$: holding a load costs current
# unless a brake holds a still axis.

# %%
import io
import time
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, display

from hybrid8.app.energy import (energy_table, energy_verdict, load_scenario, result_json,
                                run_scenario, sensitivity)

ROOT = Path.cwd() if (Path.cwd() / "validate").is_dir() else Path.cwd().parent
scenario = load_scenario(ROOT / "validate" / "data" / "welding_process.toml")
start = time.perf_counter()
run = run_scenario(scenario, progress=print)
print(f"planned and computed in {time.perf_counter() - start:.1f} s")

# %% [markdown]
# ## The plan
#
# The process has two work areas, each a box corner with five welds through six points
# (1–6 and 7–12), 1.7 m apart. The hybrid parks its platform once per area. The position is
# chosen by `plan`'s objective: feasibility, then the margin score $S$, then the static arm
# torque. The arm then welds alone. The platform moves only in the transfer 6-7. The
# serial comparator is the same arm with its upper arm and forearm 1.7× longer. Its platform
# is parked once, at one position from which it reaches all ten welds.

# %%
for i, (name, _, _) in enumerate(scenario.areas):
    r = run["hybrid_reports"][i]
    print(f"hybrid, area {name}: platform {np.round(run['hybrid_platforms'][i], 4)} m, "
          f"S = {r['objective']['S']:.3f}, smallest parallel direct measure "
          f"{r['min_singularity_measures']['parallel_direct']:.3f}, arm "
          f"{r['min_singularity_measures']['arm_position']:.3f}")
r = run["serial_reports"][0]
print(f"serial comparator: fixed base platform {np.round(run['serial_platforms'][0], 4)} m, "
      f"S = {r['objective']['S']:.3f}; smallest joint-limit margin "
      f"{min(min(x['joint_limit_margin_deg'].values()) for x in run['serial_reports']):.2f} deg")

# %% [markdown]
# ## Torques along the process (the analogues of the paper's Figs. 4–11)
#
# The steps are laid end to end in time. The hybrid's $Q_1..Q_3$ are the parallel actuators:
# they hold the platform and the arm during the welds and do work only in the transfers. Its
# $\tau_1..\tau_5$ are the arm's joint torques. For the serial robot only $\tau$ does work
# (its $\phi$ are fixed).

# %%
def along(kind):
    t0, ts, taus, powers = 0.0, [], [], []
    for e in run[f"{kind}_energy"]:
        r = e["result"]
        ts.append(r["t"] - r["t"][0] + t0)
        taus.append(r["tau"])
        powers.append(r["power"])
        t0 = ts[-1][-1]
    return np.concatenate(ts), np.concatenate(taus), np.concatenate(powers)


th, tau_h, _ = along("hybrid")
ts_, tau_s, _ = along("serial")
fig, axes = plt.subplots(3, 1, figsize=(11, 10), sharex=True, constrained_layout=True)
for j in range(3):
    axes[0].plot(th, tau_h[:, j], label=f"$Q_{j + 1}$")
for j in range(5):
    axes[1].plot(th, tau_h[:, 3 + j], label=f"$\\tau_{j + 1}$")
    axes[2].plot(ts_, tau_s[:, 3 + j], label=f"$\\tau_{j + 1}$")
axes[0].set_ylabel("hybrid: parallel\nactuators (N m)")
axes[1].set_ylabel("hybrid: arm\njoints (N m)")
axes[2].set_ylabel("serial comparator:\narm joints (N m)")
axes[2].set_xlabel("process time (s)")
for ax in axes:
    ax.grid(True, lw=0.4)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1), frameon=False)
buffer = io.BytesIO()
fig.savefig(buffer, format="png", dpi=80)
plt.close(fig)
display(Image(buffer.getvalue()))

# %% [markdown]
# ## Energy per step, beside Table III
#
# The paper's Table III has 11 steps, 1-2 … 11-12, between 12 points. Its one large hybrid
# entry, 6-7 (114.3 J), is the transfer between the areas. Our process has the same layout: 10
# welds and one transfer, so the totals compare like with like. (The closed cycle, with the
# return transfer 12-1, is the second scenario `validate/data/welding_cycle.toml`.)

# %%
PAPER = {"1-2": (0.6181, 11.1403), "2-3": (1.3263, 24.1564), "3-4": (0.2686, 4.9468),
         "4-5": (1.9857, 36.0494), "5-6": (0.3482, 6.2893), "6-7": (114.3226, 77.2069),
         "7-8": (0.5368, 9.7774), "8-9": (1.4009, 25.6590), "9-10": (0.2663, 4.7528),
         "10-11": (1.0520, 19.2781), "11-12": (0.3618, 6.6487)}
rows = sensitivity(scenario, run, progress=print)
data = result_json(scenario, run, rows)
print(energy_table(data))
print("\nthe paper's Table III (J): hybrid / serial per step")
print("  ".join(f"{k}: {h:.2f}/{s:.2f}" for k, (h, s) in PAPER.items()))
print(f"paper totals: hybrid 122.4873, serial 225.9051, saving "
      f"{100 * (1 - 122.4873 / 225.9051):.1f} %")

# %%
names = [s["name"] for s in data["steps"]]
x = np.arange(len(names))
fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 4.2), constrained_layout=True)
a1.bar(x - 0.2, [s["hybrid_J"] for s in data["steps"]], 0.4, label="hybrid")
a1.bar(x + 0.2, [s["serial_J"] for s in data["steps"]], 0.4, label="serial comparator")
a1.set_xticks(x, names, rotation=45)
a1.set_title(f"this scenario: saving {data['saving']:.1f} %")
a1.set_ylabel("consumed energy (J)")
a1.legend()
px = np.arange(len(PAPER))
a2.bar(px - 0.2, [v[0] for v in PAPER.values()], 0.4, label="hybrid")
a2.bar(px + 0.2, [v[1] for v in PAPER.values()], 0.4, label="serial")
a2.set_xticks(px, list(PAPER), rotation=45)
a2.set_title("the paper's Table III: saving 45.8 %")
a2.legend()
for ax in (a1, a2):
    ax.grid(True, axis="y", lw=0.4)
buffer = io.BytesIO()
fig.savefig(buffer, format="png", dpi=80)
plt.close(fig)
display(Image(buffer.getvalue()))

# %% [markdown]
# ## Workspace and singularity maps
#
# These use `hybrid8.app.workspace` (see its documentation for the method and error estimate).
# Besides the union of all 8 leg combinations, it maps each working mode: one leg combination
# on one side of the direct-singular surface, which a plan keeps as long as it does not pass
# through a singularity.
# The platform set is where every leg has an IK angle within its limits. The arm set is what the
# arm reaches in its own base frame. The hybrid set is their combination. Red marks where the
# direct singularity measure of the parallel robot is below the threshold. The comparator is the
# serial robot of the energy scenario.

# %%
from hybrid8.app.workspace import plot_workspace, workspace, workspace_verdicts

ws = workspace(run["hybrid"], resolution_m=0.1, compare=run["serial"])
for key in ("platform_m3", "arm_m3", "hybrid_m3", "singular_fraction", "singular_threshold",
            "resolution_m"):
    print(f"{key:20s} {ws[key]}")
print(f"comparator arm workspace: {ws['compare']['arm_m3']} m^3; hybrid / comparator = "
      f"{ws['hybrid_over_compare']:.2f}")
# Is the direct singular set really inside, or only close? The fraction below a threshold
# shrinks in proportion to the threshold when the measure crosses zero on a surface inside the
# set (a zero-level surface of a smooth function), and vanishes at a finite threshold if not.
fractions = {th: workspace(run["hybrid"], resolution_m=0.1, singular_threshold=th)["singular_fraction"]
             for th in (0.1, 0.03, 0.01)}
for th, f in fractions.items():
    print(f"direct measure below {th:5.2f}: {100 * f:5.2f} % of the platform workspace "
          f"(fraction / threshold = {f / th:.2f})")
import tempfile
with tempfile.TemporaryDirectory() as folder:
    path = Path(folder) / "workspace.png"
    plot_workspace(run["hybrid"], ws, path, compare=run["serial"])
    display(Image(path.read_bytes()))

# %% [markdown]
# ## Verdicts
#
# The verdict on each claim follows from the numbers above. The text is computed from them, so
# it changes if the scenario changes.

# %%
saving = data["saving"]
ratios = ", ".join(f"{f / th:.2f}" for th, f in fractions.items())
regen = next(r["saving"] for r in rows if r["assumption"].startswith("regenerative"))
transfers_h = sum(s["hybrid_J"] for s in data["steps"] if s["kind"] == "transfer")
welds_h = sum(s["hybrid_J"] for s in data["steps"] if s["kind"] == "weld")
welds_s = sum(s["serial_J"] for s in data["steps"] if s["kind"] == "weld")
floored = workspace(run["hybrid"], resolution_m=0.1, floor_z=0.0)
verdicts = workspace_verdicts(ws, floored)
print("1. " + verdicts["wide"])
print(f"   The comparator's fixed-base arm reaches {ws['compare']['arm_m3']:.1f} m^3: the hybrid's "
      f"union is {ws['hybrid_over_compare']:.1f} times that, its largest working mode "
      f"{max(w['hybrid_m3'] for w in ws['by_working_set']) / ws['compare']['arm_m3']:.1f} times.")
print("2. " + verdicts["singularity_free"])
print(f"   Below 0.01 the union's near-singular share is still {100 * fractions[0.01]:.1f} % "
      f"(fraction / threshold {ratios}): the measure crosses zero between the working modes, "
      "and plans keep clear of it (hybrid8 plan refuses |measure| < 0.02).")
print("3. " + energy_verdict(data))
print(f"   The transfer costs the hybrid {transfers_h:.1f} J: the parallel actuators carry large "
      "static torques and do positive work against one another. With the drive model the welds "
      f"cost the hybrid {sum(s['hybrid_electrical_J'] for s in data['steps'] if s['kind'] == 'weld'):.1f} J "
      f"against {sum(s['serial_electrical_J'] for s in data['steps'] if s['kind'] == 'weld'):.1f} J: "
      "the parked legs are held by their brakes, the comparator's arm holds its heavier links with "
      "current.")
print(f"   Regeneration (shared bus): {regen:.1f} % mechanical; the comparator's plan comes within "
      f"{data['comparator']['min_joint_limit_margin_deg']:.1f} deg of a joint limit"
      + (" (flagged)." if data["comparator"]["near_limits"] else "."))

# %%
assert [s["name"] for s in data["steps"]] == list(PAPER)
assert np.isclose(data["total"]["hybrid_J"], sum(s["hybrid_J"] for s in data["steps"]))
assert np.isclose(data["saving"], 100 * (1 - data["total"]["hybrid_J"] / data["total"]["serial_J"]))
assert welds_h < welds_s, "the arm alone welds with less energy than the larger serial arm"
assert ws["hybrid_m3"] > ws["compare"]["arm_m3"]
assert fractions[0.01] <= fractions[0.03] <= fractions[0.1]

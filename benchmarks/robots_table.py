"""The robot x controller table of docs/robots.md, measured by running the scenarios.

For each scenario (default: ``sims/pendubot.toml``, ``sims/cartpole.toml``, ``sims/furuta.toml``,
``sims/sflfjm_vertical.toml``, ``sims/sflfjm_vertical_swingup.toml``, ``sims/flexcart.toml``,
``sims/flexarm.toml``; the two flexible ones take most of the time, about half an hour each with
``--roa`` on a 2-core machine) and each of its controllers, one run as the scenario says, then:

* converged: the run did not diverge and the full state error at t_final is in the 2 % band,
  ``|x_e(T)| <= 0.02 s`` with the scale s = ``|x_e(0)|`` (regulation), or, for a run that
  starts on its reference (tracking, ``x_e(0) = 0``), the size of the reference's motion
  ``s = max_t |x_d(t) - x_d(0)|`` (Euclidean norms of the design-coordinate positions and rates
  in SI units);
* state settling time: the first time after which ``|x_e(t)| <= 0.02 s`` for the rest of the
  run (None if never); the largest ``|x_e(t)|`` of the run;
* output settling time (2 %), peak input ``max |tau|``: from :mod:`umsctl.simulation.metrics`
  on the scenario's ``output`` coordinate;
* divergence time (the simulator's stop), the final ``|x_e(T)|``;
* for every backstepping controller on a plant with one shape variable (``--internal``): the
  coupling g0 = g(x_d), the singular gain 1/g0 (where I - K b of Eq. 20 vanishes at rest),
  the internal-dynamics eigenvalues (:func:`~umsctl.controllers.backstepping.internal_dynamics`)
  for the K and output time constant T each controller's run uses (the default design's when not
  given), the stabilising K interval on a 0.01 grid over [-20, 20] with the paper's T = 1 s;
  and, from twice the scenario's initial error, the
  escape: 1 - K b of Eq. 20 (:meth:`BlockBackstepping.diagnostics`) and the commanded
  acceleration u at t = 0 and at the last of 400 samples before the divergence;
* region of attraction along the scenario's initial offset (``--roa``): the initial error is
  scaled by k = 1, 2, ... (``x_0(k) = x_d + k (x_0 - x_d)``, so k = 3 is a 0.3 rad tilt for a
  0.1 rad scenario) and the largest k for which this and every smaller k converge is
  reported; the scan stops at the first failure or at ``--roa-max``. A controller that cannot be
  built from a start (the default backstepping design finds no candidate passing its check run
  from there) counts as not converging. The default backstepping design knows each start (the
  runner passes it), so its gains may differ between the k.

Usage::

    python benchmarks/robots_table.py [--roa] [--roa-max 15] [--internal] [--json] [SCENARIO ...]

Prints a markdown table (or one JSON object with ``--json``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from umsctl.controllers.backstepping import internal_dynamics
from umsctl.controllers.registry import make_controller
from umsctl.exceptions import ParameterError, UmsctlError
from umsctl.simulation.runner import RunOutcome, build_controller, build_plant, design_plant, reference_from_spec, run_controller
from umsctl.simulation.scenario import Scenario, load_scenario
from umsctl.ums.form import UMSForm

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("pendubot", "cartpole", "furuta", "sflfjm_vertical", "sflfjm_vertical_swingup", "flexcart", "flexarm")
BAND = 0.02


def state_error_norm(outcome: RunOutcome) -> np.ndarray:
    """|x_e(t)|, shape (T,): norm of (e, e_dot) in design coordinates (SI units)."""
    return np.linalg.norm(np.hstack([outcome.error, outcome.error_rate]), axis=1)


def judge(outcome: RunOutcome) -> dict:
    """Converged flag, state settling time and final error of one run (definitions above)."""
    norm = state_error_norm(outcome)
    r = outcome.result
    scale = float(norm[0])
    if scale == 0.0:                                    # tracking from the reference
        x_d = np.hstack([outcome.q - outcome.error, outcome.v - outcome.error_rate])
        scale = float(np.max(np.linalg.norm(x_d - x_d[0], axis=1)))
    converged = bool(not r.diverged and norm[-1] <= BAND * scale)
    outside = np.flatnonzero(norm > BAND * scale)
    if r.diverged or outside.size and outside[-1] == norm.size - 1:
        settle = None
    else:
        settle = float(r.t[outside[-1] + 1]) if outside.size else float(r.t[0])
    return {"converged": converged, "state_settling_time": settle,
            "final_state_error": float(norm[-1]), "max_state_error": float(np.max(norm))}


def roa_scale(scenario: Scenario, label: str, plant, k_max: int) -> int:
    """Largest k <= k_max with every initial error scale 1..k converging (0 if k = 1 fails)."""
    x_d = scenario.reference.state
    offset = scenario.initial_state - x_d
    if scenario.reference.kind != "regulation":
        raise ValueError(f"{scenario.path}: the region-of-attraction scan is for regulation scenarios")
    spec = scenario.controller(label)
    for k in range(1, k_max + 1):
        run = dataclasses.replace(scenario, initial_state=x_d + k * offset)
        try:
            converged = judge(run_controller(run, spec, plant))["converged"]
        except UmsctlError:                     # e.g. no default design passes its check from there
            converged = False
        if not converged:
            return k - 1
    return k_max


def escape(scenario: Scenario, spec, plant) -> dict:
    """1 - K b and u at t = 0 and just before the divergence, from twice the initial error."""
    x_d = scenario.reference.state
    run = dataclasses.replace(scenario, initial_state=x_d + 2.0 * (scenario.initial_state - x_d))
    try:
        t_div = run_controller(run, spec, plant).result.t_diverged
    except UmsctlError:                     # the default design finds no candidate from there
        return {"escape_time": None, "no_design": True}
    if t_div is None:
        return {"escape_time": None}
    run = dataclasses.replace(run, settings=dataclasses.replace(run.settings, output_rate=400.0 / t_div))
    result = run_controller(run, spec, plant, t_final=t_div).result
    gains = {("lam" if k == "lambda" else k): v for k, v in spec.gains.items()}
    design = design_plant(plant, scenario.plant.coordinates)
    controller = make_controller(spec.type, plant, reference_from_spec(scenario.reference, design, t_div), **gains)
    ends = [controller.diagnostics(result.t[i], result.q[i], result.v[i], result.xi[i]) for i in (0, -1)]
    return {"escape_time": t_div, "one_minus_Kb": [float(1.0 - controller.K[0] @ d.b[:, 0]) for d in ends],
            "u": [float(d.u[0]) for d in ends]}


def internal_facts(scenario: Scenario, plant) -> list[dict]:
    """Internal-dynamics facts of each backstepping controller (one shape variable only)."""
    design = design_plant(plant, scenario.plant.coordinates)
    form = UMSForm(design)
    if form.n_x != 1 or form.n_s != 1:
        return []
    if scenario.reference.kind != "regulation":
        return []
    q_d = scenario.reference.state[0::2]
    g0 = float(form.drift(q_d, np.zeros(design.n))[1][0, 0])

    def eig(K: float, T: float = 1.0) -> list[float]:
        return sorted(np.linalg.eigvals(internal_dynamics(form, q_d, np.array([[K]]), T)).real.tolist())

    grid = np.round(np.arange(-20.0, 20.005, 0.01), 2)
    stable = [K for K in grid if abs(K * g0 - 1.0) > 1e-9 and max(eig(K)) < 0.0]
    reference = reference_from_spec(scenario.reference, design, scenario.settings.t_final)
    rows = []
    for spec in scenario.controllers:
        if spec.type != "backstepping":
            continue
        try:                        # the K and T the run uses (the default design's, if designed)
            c = build_controller(scenario, spec, design, reference)
        except ParameterError:      # no admissible design
            continue
        K, T = float(c.K[0, 0]), c.T
        rows.append({**escape(scenario, spec, plant), "scenario": scenario.path.stem, "controller": spec.label, "g0": g0,
                     "singular_K": 1.0 / g0, "K": K, "T": T, "one_minus_K_g0": 1.0 - K * g0, "eigenvalues": eig(K, T),
                     "stable_K_range": [min(stable), max(stable)] if stable else None})
    return rows


def measure(path: Path, roa: bool, roa_max: int) -> list[dict]:
    """One record per controller of the scenario at ``path``."""
    scenario = load_scenario(path)
    plant = build_plant(scenario.plant, scenario.path)
    unit = "N" if plant.units[plant.index(plant.input_names[0])] == "m" else "N m"
    rows = []
    for spec in scenario.controllers:
        outcome = run_controller(scenario, spec, plant)
        r, m = outcome.result, outcome.metrics
        row = {"scenario": path.stem, "title": scenario.title, "controller": spec.label,
               "diverged": r.diverged, "t_diverged": r.t_diverged, **judge(outcome),
               "output": scenario.plant.output, "output_settling_time": m.settling_time,
               "peak_input": m.peak_torque, "input_unit": unit, "t_final": float(r.t[-1]),
               "initial_state_error": float(state_error_norm(outcome)[0])}
        if roa and scenario.reference.kind == "regulation":
            row["roa_scale"] = roa_scale(scenario, spec.label, plant, roa_max)
        rows.append(row)
    return rows


def _f(x, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def markdown(rows: list[dict]) -> str:
    """The table of docs/robots.md."""
    roa = any("roa_scale" in r for r in rows)
    head = ("| robot (scenario) | controller | converged | state settling [s] | output settling [s] "
            "| peak input | max abs(x_e) | final abs(x_e) | diverged at [s] |" + (" ROA scale k |" if roa else ""))
    lines = [head, "|" + "---|" * (10 if roa else 9)]
    for r in rows:
        lines.append(
            f"| {r['scenario']} | {r['controller']} | {'yes' if r['converged'] else 'no'} | "
            f"{_f(r['state_settling_time'], '.2f')} | {_f(r['output_settling_time'], '.2f')} "
            f"({r['output']}) | {r['peak_input']:.3g} {r['input_unit']} | {r['max_state_error']:.2g} | "
            f"{r['final_state_error']:.2g} | {_f(r['t_diverged'], '.3g')} |"
            + (f" {r.get('roa_scale', '-')} |" if roa else ""))
    return "\n".join(lines)


def internal_markdown(rows: list[dict]) -> str:
    """The internal-dynamics table of docs/robots.md."""
    lines = ["| robot | controller | g0 | singular K = 1/g0 | K | T [s] | 1 - K g0 | internal eigenvalues [1/s] "
             "| stabilising K on the grid at T = 1 s | from 2x the offset: escape at [s], 1 - K b, u (start -> end) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        rng = r["stable_K_range"]
        lines.append(f"| {r['scenario']} | {r['controller']} | {r['g0']:.4g} | {r['singular_K']:.5g} | "
                     f"{r['K']:.5g} | {r['T']:.3g} | {r['one_minus_K_g0']:.3g} | {', '.join(f'{e:.4g}' for e in r['eigenvalues'])} | "
                     + ("none" if rng is None else f"[{rng[0]:.2f}, {rng[1]:.2f}]") + " | "
                     + ("no design from there" if r.get("no_design") else "no escape" if r["escape_time"] is None else
                        f"{r['escape_time']:.3g}: {r['one_minus_Kb'][0]:.3g} -> {r['one_minus_Kb'][1]:.3g}, "
                        f"{r['u'][0]:.3g} -> {r['u'][1]:.3g}") + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scenarios", nargs="*", help="scenario files (default: SCENARIOS, in sims/)")
    parser.add_argument("--roa", action="store_true", help="scan the region of attraction (slower)")
    parser.add_argument("--roa-max", type=int, default=15, help="largest initial-error scale k tried")
    parser.add_argument("--internal", action="store_true",
                        help="also the backstepping internal-dynamics facts (one shape variable)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    paths = [Path(p) for p in args.scenarios] or [ROOT / "sims" / f"{s}.toml" for s in SCENARIOS]
    rows = [row for path in paths for row in measure(path, args.roa, args.roa_max)]
    facts = []
    if args.internal:
        for path in paths:
            scenario = load_scenario(path)
            facts += internal_facts(scenario, build_plant(scenario.plant, scenario.path))
    if args.json:
        print(json.dumps({"rows": rows, "internal": facts}))
    else:
        print(markdown(rows))
        if facts:
            print()
            print(internal_markdown(facts))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

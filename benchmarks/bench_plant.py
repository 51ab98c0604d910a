"""Microseconds per call of the SFLFJM plant: Pinocchio plant vs closed form vs bare Pinocchio.

Times M(q), h(q, v) and the forward dynamics of the URDF-built PinocchioPlant (paper variant,
2 modes) and of AnalyticSFLFJM (the Appendix's closed form), next to the bare Pinocchio call on
the model's 2 rigid DOF (crba, nonLinearEffects, aba: no springs, no modes). Each figure is the
median over ``--repeat`` timeit repeats of ``--number`` calls.

Usage::

    python benchmarks/bench_plant.py [--json] [--repeat 7] [--number 20000]

Goals (reported, not asserted): plant/analytic <= 1.0, plant/bare <= 5.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import timeit

import numpy as np
import pinocchio as pin

from umsctl.plant import load_plant
from umsctl.plant.analytic_sflfjm import PAPER, AnalyticSFLFJM


def _median_us(fn, repeat: int, number: int) -> float:
    times = timeit.Timer(fn).repeat(repeat=repeat, number=number)
    return statistics.median(times) / number * 1e6


def run(repeat: int, number: int) -> dict:
    """Time every operation; returns a JSON-ready dict."""
    plant = load_plant("sflfjm", variant="paper", n_modes=2)
    analytic = AnalyticSFLFJM(PAPER)
    model = plant.model.copy()  # the rigid part alone: rotor (with armature) and undeformed link
    data = model.createData()
    rng = np.random.default_rng(0)
    q = np.concatenate([rng.uniform(-np.pi, np.pi, 2), rng.uniform(-1e-3, 1e-3, 2)])
    v = np.concatenate([rng.uniform(-10, 10, 2), rng.uniform(-1, 1, 2)])
    tau = np.array([0.3])
    qr, vr, tr = q[:2].copy(), v[:2].copy(), np.array([0.3, 0.0])
    cases = {
        "M(q)": (lambda: plant.mass_matrix(q), lambda: analytic.mass_matrix(q),
                 lambda: pin.crba(model, data, qr), "crba"),
        "h(q, v)": (lambda: plant.nonlinear_effects(q, v), lambda: analytic.nonlinear_effects(q, v),
                    lambda: pin.nonLinearEffects(model, data, qr, vr), "nonLinearEffects"),
        "forward dynamics": (lambda: plant.forward_dynamics(q, v, tau),
                             lambda: analytic.forward_dynamics(q, v, tau),
                             lambda: pin.aba(model, data, qr, vr, tr), "aba"),
    }
    rows = []
    for name, (f_plant, f_analytic, f_bare, bare_name) in cases.items():
        t_plant = _median_us(f_plant, repeat, number)
        t_analytic = _median_us(f_analytic, repeat, number)
        t_bare = _median_us(f_bare, repeat, number)
        rows.append({"operation": name, "plant_us": t_plant, "analytic_us": t_analytic,
                     "bare_pin_us": t_bare, "bare_pin_call": bare_name,
                     "plant_over_analytic": t_plant / t_analytic, "plant_over_bare": t_plant / t_bare})
    return {"python": platform.python_version(), "pinocchio": pin.__version__, "numpy": np.__version__,
            "repeat": repeat, "number": number, "rows": rows}


def format_table(result: dict) -> str:
    """Plain-text table of :func:`run`'s result."""
    head = (f"{'operation':<18} {'plant us':>9} {'analytic us':>12} {'bare pin us':>12} "
            f"{'plant/analytic':>15} {'plant/bare':>11}  bare call")
    lines = [f"SFLFJM paper variant, 2 modes; median of {result['repeat']} x {result['number']} calls "
             f"(Python {result['python']}, pinocchio {result['pinocchio']}, numpy {result['numpy']})",
             head, "-" * len(head)]
    for r in result["rows"]:
        lines.append(f"{r['operation']:<18} {r['plant_us']:>9.2f} {r['analytic_us']:>12.2f} "
                     f"{r['bare_pin_us']:>12.2f} {r['plant_over_analytic']:>15.2f} "
                     f"{r['plant_over_bare']:>11.2f}  pin.{r['bare_pin_call']} (2 rigid DOF)")
    lines.append("goals: plant/analytic <= 1.0, plant/bare <= 5 (reported, not asserted)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print JSON instead of the table")
    parser.add_argument("--repeat", type=int, default=7, help="timeit repeats (median taken)")
    parser.add_argument("--number", type=int, default=20000, help="calls per repeat")
    args = parser.parse_args(argv)
    result = run(args.repeat, args.number)
    print(json.dumps(result, indent=2) if args.json else format_table(result))


if __name__ == "__main__":
    main()

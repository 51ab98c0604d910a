"""Benchmark: wall time of each controller's 5 s paper run and of the whole comparison.

Prints a table (or ``--json``): per controller the wall time, the factor faster than real time
(5 s simulated / wall), right-hand-side evaluations, and the microseconds per evaluation next to
the cost of one bare plant forward-dynamics call measured in the same run (the rest is the
controller and the integrator). Goals (reported, not asserted): every converging controller
at least 10x faster than real time; the whole ``umsctl compare`` under 20 s.

Run: ``python benchmarks/bench_simulation.py [--json]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import timeit
from pathlib import Path

import numpy as np

from umsctl.simulation.runner import build_plant, run_controller
from umsctl.simulation.scenario import load_scenario

SCENARIO = Path(__file__).resolve().parents[1] / "sims" / "paper_regulation.toml"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    scenario = load_scenario(SCENARIO)
    plant = build_plant(scenario.plant)
    q, v, tau = np.array([0.3, 0.2, 1e-3, -1e-4]), np.array([1.0, 0.5, 0.01, 0.02]), np.array([0.1])
    n = 20000
    fd_us = min(timeit.repeat(lambda: plant.forward_dynamics(q, v, tau), number=n, repeat=5)) / n * 1e6
    rows = []
    for spec in scenario.controllers:
        o = run_controller(scenario, spec, plant)
        r = o.result
        sim = r.t[-1] if r.t.size else 0.0
        rows.append({"controller": spec.label, "diverged": r.diverged, "simulated_s": float(sim),
                     "wall_s": r.wall_time, "x_real_time": float(sim / r.wall_time) if r.wall_time else None,
                     "evaluations": r.n_evaluations, "us_per_evaluation": r.wall_time / max(r.n_evaluations, 1) * 1e6})
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "umsctl", "compare", str(SCENARIO), "--json"], check=True,
                   capture_output=True)
    compare_s = time.perf_counter() - start
    if args.json:
        print(json.dumps({"forward_dynamics_us": fd_us, "runs": rows, "compare_wall_s": compare_s}))
        return 0
    print(f"paper scenario {SCENARIO.name}; one plant forward_dynamics call: {fd_us:.2f} us")
    print(f"{'controller':<24}{'diverged':>9}{'sim [s]':>9}{'wall [s]':>10}{'x real time':>13}"
          f"{'evals':>9}{'us/eval':>9}{'goal >=10x':>12}")
    for r in rows:
        goal = "-" if r["diverged"] else ("met" if r["x_real_time"] >= 10 else "MISSED")
        print(f"{r['controller']:<24}{str(r['diverged']):>9}{r['simulated_s']:>9.3f}{r['wall_s']:>10.3f}"
              f"{r['x_real_time']:>13.1f}{r['evaluations']:>9d}{r['us_per_evaluation']:>9.1f}{goal:>12}")
    print(f"whole `umsctl compare` (new process, all controllers): {compare_s:.2f} s "
          f"(goal < 20 s: {'met' if compare_s < 20 else 'MISSED'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

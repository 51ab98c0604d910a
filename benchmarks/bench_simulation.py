"""Benchmark: simulation speed, each figure next to a reference measured in the same run.

Sections (all printed as tables; ``--json`` prints one JSON object instead):

* ``paper``: each controller's 5 s paper run, the whole :func:`simulate` timed (integration,
  outputs and torques, after one warm-up run that loads numba's cached machine code), with
  the integrator ``auto`` chose, against ``lsoda`` (the former
  default, the Python path); real-time factor, evaluations, and one bare forward-dynamics
  call as the unit.
  Goal: every controller >= 30x real time.
* ``compare``: ``umsctl compare`` of the paper scenario in a new process (start-up included),
  next to ``python -c "import umsctl.cli"`` alone. Goal: < 2 s.
* ``table1``: the ``table1`` plant with N modes (default 1, 2, 4; ``--full`` adds 8), LQR and
  backstepping, 5 s: ``auto`` against plain ``lsoda``, real-time factor, evaluations and the
  final-state difference against a 100x tighter run; and the fixed-step ``etd2`` at h = 1 ms
  beside it, with both errors against the tight run. Goals: N = 8 at least real time, N = 4
  at least 10x.
* ``batch``: paper LQR runs from random initial tilts through :class:`~umsctl.simulation.batch.Batch`
  on 1 and 2 processes, against a loop of ``run_controller`` (which rebuilds plant and
  controller); runs per second and the projected time of 1000 runs. Goal: 1000 runs < 20 s
  on 2 cores.
* ``pendubot``: 10 s of LQR on the Pendubot (example-robot-data's URDF, loaded by both), umsctl
  (``auto``) against MuJoCo's fixed-step RK4 with the law evaluated at every stage (a control
  callback), each at the largest MuJoCo step whose error (largest state difference every 0.1 s
  against a tight umsctl reference) is no larger than umsctl's. Goal: umsctl's time per simulated second no worse.

Where a goal is missed the table says by how much; docs/simulation.md says why.

Run: ``python benchmarks/bench_simulation.py [--full] [--sections paper,compare,...] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import timeit
from dataclasses import replace
from pathlib import Path

import numpy as np

from umsctl.simulation.batch import Batch, Case
from umsctl.simulation.runner import build_controller, build_plant, design_plant, reference_from_spec, run_controller
from umsctl.simulation.scenario import ControllerSpec, ReferenceSpec, load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "sims" / "paper_regulation.toml"
PENDUBOT = ROOT / "sims" / "pendubot.toml"
#: Largest N with the LSODA reference run in the table1 section: at N = 8 LSODA's steps
#: collapse (issue 12: 2.15 s simulated after 60 s), so the reference would take minutes.
LSODA_REFERENCE_MODES = 4
#: The Pendubot comparison measures errors on this grid (s).
SAMPLE_EVERY = 0.1
SECTIONS = ("paper", "compare", "table1", "batch", "pendubot")
#: Step of the fixed-step exponential integrator in the table1 section (s).
ETD2_STEP = 1e-3


def _goal(value: float, target: float, larger_is_better: bool = True) -> str:
    ok = value >= target if larger_is_better else value <= target
    if ok:
        return "met"
    factor = target / value if larger_is_better else value / target
    return f"MISSED by {factor:.1f}x"


def _with(scenario, **settings):
    return replace(scenario, settings=replace(scenario.settings, **settings))


def bench_paper() -> dict:
    scenario = load_scenario(SCENARIO)
    plant = build_plant(scenario.plant)
    q, v, tau = np.array([0.3, 0.2, 1e-3, -1e-4]), np.array([1.0, 0.5, 0.01, 0.02]), np.array([0.1])
    n = 20000
    fd_us = min(timeit.repeat(lambda: plant.forward_dynamics(q, v, tau), number=n, repeat=5)) / n * 1e6
    rows = []
    for spec in scenario.controllers:   # warm-up: numba's cache loaded (or, once per install, compiled)
        run_controller(_with(scenario, t_final=0.01), spec, plant)
    for spec in scenario.controllers:
        row = {"controller": spec.label}
        for key, integrator in (("auto", "auto"), ("lsoda", "lsoda")):
            cpu = time.process_time()
            r = run_controller(_with(scenario, integrator=integrator), spec, plant).result
            cpu = time.process_time() - cpu
            sim = float(r.t[-1]) if r.t.size else 0.0
            row[key] = {"integrator": r.settings.integrator, "diverged": r.diverged, "wall_s": r.wall_time,
                        "x_real_time": sim / r.wall_time, "evaluations": r.n_evaluations, "cpu_s": cpu}
        rows.append(row)
    return {"forward_dynamics_us": fd_us, "runs": rows}


def print_paper(res: dict) -> None:
    print(f"\n== paper scenario (N = 2, 5 s); one forward_dynamics call: {res['forward_dynamics_us']:.2f} us")
    print("(cpu: process CPU time of the whole run_controller, controller build and metrics included;"
          " robust to other jobs' load)")
    print(f"{'controller':<24}{'auto':>7}{'wall [s]':>10}{'x RT':>8}{'cpu [s]':>9}{'evals':>8}   |{'lsoda wall':>11}"
          f"{'x RT':>8}{'cpu [s]':>9}{'evals':>8}   goal >= 30x")
    for row in res["runs"]:
        a, b = row["auto"], row["lsoda"]
        goal = "- (diverges)" if a["diverged"] else _goal(a["x_real_time"], 30.0)
        print(f"{row['controller']:<24}{a['integrator']:>7}{a['wall_s']:>10.3f}{a['x_real_time']:>8.1f}{a['cpu_s']:>9.3f}"
              f"{a['evaluations']:>8d}   |{b['wall_s']:>11.3f}{b['x_real_time']:>8.1f}{b['cpu_s']:>9.3f}"
              f"{b['evaluations']:>8d}   {goal}")


def bench_compare() -> dict:
    def timed(cmd):
        start = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
        return time.perf_counter() - start
    py = sys.executable
    return {"import_s": timed([py, "-c", "import umsctl.cli; umsctl.cli.build_parser()"]),
            "compare_s": timed([py, "-m", "umsctl", "compare", str(SCENARIO), "--json"])}


def print_compare(res: dict) -> None:
    print(f"\n== `umsctl compare {SCENARIO.name} --json` in a new process: {res['compare_s']:.2f} s "
          f"(start-up alone {res['import_s']:.2f} s); goal < 2 s: {_goal(res['compare_s'], 2.0, False)}")


def _table1(n_modes: int):
    base = load_scenario(SCENARIO)
    nx = 2 * (n_modes + 2)
    xd = np.zeros(nx)
    xd[0], xd[2] = np.pi / 2, np.pi / 4
    scenario = replace(base, plant=replace(base.plant, variant="table1", n_modes=n_modes),
                       initial_state=np.zeros(nx), reference=ReferenceSpec("regulation", state=xd))
    # Eq. 49's pattern extended to N modes (the printed Q exists for N = 2 only)
    q_diag = [1.0, 0.1, 0.5, 0.05] + [100.0, 2.0] * n_modes
    return scenario, [ControllerSpec("lqr", "LQR", {"Q": q_diag, "R": 0.1}),
                      ControllerSpec("backstepping", "backstepping", {}, "paper")]


def bench_table1(modes: list[int], controllers: list[str] | None = None) -> list[dict]:
    rows = []
    for n_modes in modes:
        scenario, specs = _table1(n_modes)
        plant = build_plant(scenario.plant)
        for spec in specs:
            if controllers and spec.label not in controllers:
                continue
            start = time.perf_counter()
            auto = run_controller(scenario, spec, plant)
            design = time.perf_counter() - start - auto.result.wall_time
            r = auto.result
            tight = run_controller(_with(scenario, rtol=scenario.settings.rtol / 100,
                                         atol=scenario.settings.atol / 100), spec, plant).result
            if (tight.diverged and not r.diverged and tight.settings.integrator != "lsoda"
                    and n_modes <= LSODA_REFERENCE_MODES):
                # Radau at rtol 1e-10 can stop with a collapsed step where the law's rounding noise
                # exceeds the tolerance (table1 N = 4 backstepping at 1.44 s); LSODA completes
                print(f"  ... the tight {tight.settings.integrator} reference stopped at {tight.t[-1]:.3f} s "
                      f"({tight.reason}); LSODA instead", file=sys.stderr)
                tight = run_controller(_with(scenario, integrator="lsoda", rtol=scenario.settings.rtol / 100,
                                             atol=scenario.settings.atol / 100), spec, plant).result
            fixed = run_controller(_with(scenario, integrator="etd2", dt=ETD2_STEP), spec, plant).result
            row = {"N": n_modes, "controller": spec.label, "integrator": r.settings.integrator,
                   "wall_s": r.wall_time, "x_real_time": float(r.t[-1]) / r.wall_time,
                   "evaluations": r.n_evaluations, "final_state_error": _final_error(r, tight),
                   "rigid_error": _rigid_error(r, tight), "design_s": design,
                   "etd2_wall_s": fixed.wall_time, "etd2_x_real_time": float(fixed.t[-1]) / fixed.wall_time,
                   "etd2_final_state_error": _final_error(fixed, tight), "etd2_rigid_error": _rigid_error(fixed, tight),
                   "etd2_diverged": fixed.diverged}
            if r.settings.integrator != "lsoda" and n_modes <= LSODA_REFERENCE_MODES:
                ref = run_controller(_with(scenario, integrator="lsoda"), spec, plant).result
                row["lsoda_wall_s"] = ref.wall_time
                row["lsoda_simulated_s"] = float(ref.t[-1])
            rows.append(row)
            print(f"  ... N = {n_modes} {spec.label}: {r.settings.integrator} {r.wall_time:.2f} s "
                  f"(rigid error {row['rigid_error']:.1e}); etd2 {fixed.wall_time:.2f} s "
                  f"(rigid error {row['etd2_rigid_error']:.1e})", file=sys.stderr, flush=True)
    return rows


def _final_error(run, reference) -> float:
    """Largest difference of the final (q, v), in the plant's units (inf: the run diverged; nan:
    the reference stopped early)."""
    if reference.diverged:
        return float("nan")
    if run.diverged:
        return float("inf")
    return float(np.max(np.abs(np.concatenate([run.q[-1] - reference.q[-1], run.v[-1] - reference.v[-1]]))))


def _rigid_error(run, reference) -> float:
    """Largest difference of the two rigid angles over the run, relative to their largest value."""
    if reference.diverged:
        return float("nan")
    if run.diverged:
        return float("inf")
    return float(np.max(np.abs(run.q[:, :2] - reference.q[:, :2])) / np.max(np.abs(reference.q[:, :2])))


def print_table1(rows: list[dict]) -> None:
    print("\n== table1 plant, 5 s (controller design time apart, not in wall)")
    print(f"{'N':>3} {'controller':<14}{'auto':>7}{'wall [s]':>10}{'x RT':>8}{'evals':>9}{'|dx| vs tight':>15}"
          f"{'design [s]':>11}{'lsoda wall':>12}   goal")
    for r in rows:
        target = 1.0 if r["N"] >= 8 else (10.0 if r["N"] >= 4 else 30.0)
        lsoda = (f"{r['lsoda_wall_s']:>12.2f}" if "lsoda_wall_s" in r else f"{'(same)':>12}")
        print(f"{r['N']:>3} {r['controller']:<14}{r['integrator']:>7}{r['wall_s']:>10.2f}{r['x_real_time']:>8.1f}"
              f"{r['evaluations']:>9d}{r['final_state_error']:>15.2e}{r['design_s']:>11.2f}{lsoda}"
              f"   >= {target:g}x: {_goal(r['x_real_time'], target)}")
    print(f"\n   etd2 at h = {ETD2_STEP * 1e3:g} ms against `auto` (errors against the tight run: rigid angles"
          " over the run, relative; final state, absolute)")
    print(f"{'N':>3} {'controller':<14}{'auto x RT':>10}{'rigid err':>11}{'final err':>11}   |"
          f"{'etd2 x RT':>10}{'rigid err':>11}{'final err':>11}")
    for r in rows:
        print(f"{r['N']:>3} {r['controller']:<14}{r['x_real_time']:>10.1f}{r['rigid_error']:>11.1e}"
              f"{r['final_state_error']:>11.1e}   |{r['etd2_x_real_time']:>10.1f}{r['etd2_rigid_error']:>11.1e}"
              f"{r['etd2_final_state_error']:>11.1e}{'  (diverged)' if r['etd2_diverged'] else ''}")


def bench_batch(runs: int) -> dict:
    scenario = load_scenario(SCENARIO)
    rng = np.random.default_rng(0)
    cases = [Case(np.array([rng.uniform(-0.2, 0.2) + np.pi / 2, 0.0, rng.uniform(-0.2, 0.2) + np.pi / 4,
                            0.0, 0.0, 0.0, 0.0, 0.0]) * rng.uniform(0.0, 1.0)) for _ in range(runs)]
    batch = Batch(scenario, "LQR")
    out = {"runs": runs}
    for processes in (1, 2):
        start, cpu = time.perf_counter(), _cpu()
        batch.run(cases, processes=processes)
        out[f"batch_{processes}_s"] = time.perf_counter() - start
        out[f"batch_{processes}_cpu_s"] = _cpu() - cpu
    spec = scenario.controller("LQR")
    reference = min(runs, 10)
    start = time.perf_counter()
    for case in cases[:reference]:
        run_controller(replace(scenario, initial_state=case.state), spec)
    out["loop_per_run_s"] = (time.perf_counter() - start) / reference
    return out


def _cpu() -> float:
    """CPU seconds of this process and of its finished children (the batch's workers)."""
    import resource

    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def print_batch(res: dict) -> None:
    n = res["runs"]
    print(f"\n== batch: {n} paper LQR runs (5 s each) from random initial states")
    print(f"{'':<34}{'runs/s':>9}{'1000 runs [s]':>15}{'CPU/run [ms]':>14}{'1000 on 2 idle cores [s]':>26}"
          "   goal < 20 s")
    loop = res["loop_per_run_s"]
    print(f"{'run_controller loop (rebuilds)':<34}{1 / loop:>9.2f}{1000 * loop:>15.1f}")
    for p in (1, 2):
        per = res[f"batch_{p}_s"] / n
        cpu = res[f"batch_{p}_cpu_s"] / n
        idle = 1000 * cpu / 2   # the CPU work spread over two free cores
        goal = _goal(idle, 20.0, False) if p == 2 else ""
        print(f"{f'Batch.run, {p} process(es)':<34}{1 / per:>9.2f}{1000 * per:>15.1f}{1e3 * cpu:>14.1f}"
              f"{idle:>26.1f}   {goal}")


def _mujoco_model(urdf: Path):
    """MuJoCo's model of the URDF through the tests' loader (tests/robots/mujoco_reference.py:
    stripped, the viscous <dynamics damping> kept as dof_damping, as umsctl models it),
    constraints off, RK4."""
    import mujoco

    sys.path.insert(0, str(ROOT / "tests"))
    from robots.mujoco_reference import compile_model

    m, _ = compile_model(urdf.read_text())
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    return m


def bench_pendubot(t_final: float = 10.0) -> dict:
    import mujoco

    scenario = _with(load_scenario(PENDUBOT), t_final=t_final)
    spec = scenario.controller("LQR")
    plant = build_plant(scenario.plant)
    run_controller(_with(scenario, t_final=0.01), spec, plant)   # warm-up: imports and numba's cache
    ours = run_controller(scenario, spec, plant)
    tight = run_controller(_with(scenario, rtol=1e-12, atol=1e-14), spec, plant)
    every = int(round(scenario.settings.output_rate * SAMPLE_EVERY))  # outputs at multiples of 0.1 s

    def states(r):
        return np.hstack([r.q, r.v])[::every]
    x_ref = states(tight.result)
    err_ours = float(np.max(np.abs(states(ours.result) - x_ref)))
    x0 = scenario.initial_state.reshape(-1, 2)
    design = design_plant(plant, scenario.plant.coordinates)
    ours_controller = build_controller(scenario, spec, design,
                                       reference_from_spec(scenario.reference, design, t_final))
    m = _mujoco_model(Path(plant.description.path))
    d = mujoco.MjData(m)
    qadr = [m.jnt_qposadr[m.joint(name).id] for name in plant.names]
    vadr = [m.jnt_dofadr[m.joint(name).id] for name in plant.names]
    act = vadr[plant.index(plant.input_names[0])]
    empty = np.zeros(0)

    def law(model, data):
        tau, _ = ours_controller.evaluate(data.time, data.qpos[qadr], data.qvel[vadr], empty)
        data.qfrc_applied[act] = tau[0]

    rows = []
    mujoco.set_mjcb_control(law)
    try:
        for h in (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4):
            m.opt.timestep = h
            mujoco.mj_resetData(m, d)
            d.qpos[qadr], d.qvel[vadr] = x0[:, 0], x0[:, 1]
            per_sample = int(round(SAMPLE_EVERY / h))
            got = [np.concatenate([d.qpos[qadr], d.qvel[vadr]])]
            start = time.perf_counter()
            for _ in range(len(x_ref) - 1):
                for _ in range(per_sample):
                    mujoco.mj_step(m, d)
                got.append(np.concatenate([d.qpos[qadr], d.qvel[vadr]]))
            wall = time.perf_counter() - start
            err = float(np.max(np.abs(np.array(got) - x_ref)))
            rows.append({"h": h, "wall_s": wall, "error": err})
    finally:
        mujoco.set_mjcb_control(None)
    match = next((r for r in rows if r["error"] <= err_ours), None)
    return {"t_final": t_final, "umsctl": {"integrator": ours.result.settings.integrator,
                                           "wall_s": ours.result.wall_time, "error": err_ours},
            "mujoco": rows, "mujoco_match": match}


def print_pendubot(res: dict) -> None:
    T = res["t_final"]
    u = res["umsctl"]
    print(f"\n== Pendubot, LQR, {T:g} s; error = max |state - tight umsctl reference (rtol 1e-12)| "
          f"every {SAMPLE_EVERY:g} s")
    print(f"{'':<34}{'wall [s]':>10}{'ms per sim s':>14}{'error':>11}")
    print(f"{'umsctl (' + u['integrator'] + ')':<34}{u['wall_s']:>10.3f}{1e3 * u['wall_s'] / T:>14.2f}{u['error']:>11.1e}")
    for r in res["mujoco"]:
        label = f"MuJoCo RK4, h = {r['h']:g} s"
        print(f"{label:<34}{r['wall_s']:>10.3f}{1e3 * r['wall_s'] / T:>14.2f}{r['error']:>11.1e}")
    match = res["mujoco_match"]
    if match is None:
        print("no MuJoCo step tried reaches umsctl's accuracy (goal: met, MuJoCo slower at every step tried)")
    else:
        print(f"at equal accuracy (MuJoCo h = {match['h']:g} s): umsctl {1e3 * u['wall_s'] / T:.2f} ms, MuJoCo "
              f"{1e3 * match['wall_s'] / T:.2f} ms per simulated s; goal no worse: "
              f"{_goal(u['wall_s'], match['wall_s'], False)}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--full", action="store_true", help="table1 with N = 8 too, 1000 batch runs")
    parser.add_argument("--sections", default=",".join(SECTIONS), help=f"comma-separated from {', '.join(SECTIONS)}")
    parser.add_argument("--batch-runs", type=int, help="runs of the batch section (default 40, --full 1000)")
    parser.add_argument("--modes", help="table1: comma-separated N (default 1,2,4; --full 1,2,4,8)")
    parser.add_argument("--controllers", help="table1: comma-separated labels (default LQR,backstepping)")
    args = parser.parse_args()
    sections = [s.strip() for s in args.sections.split(",") if s.strip()]
    unknown = set(sections) - set(SECTIONS)
    if unknown:
        parser.error(f"unknown sections {sorted(unknown)}")
    runs = {"paper": bench_paper, "compare": bench_compare, "pendubot": bench_pendubot,
            "table1": lambda: bench_table1([int(n) for n in args.modes.split(",")] if args.modes else
                                           [1, 2, 4, 8] if args.full else [1, 2, 4],
                                           args.controllers.split(",") if args.controllers else None),
            "batch": lambda: bench_batch(args.batch_runs or (1000 if args.full else 40))}
    out = {}
    for name in sections:   # in the order asked for; each table printed as soon as measured
        out[name] = runs[name]()
        if not args.json:
            globals()[f"print_{name}"](out[name])
            sys.stdout.flush()
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The exponential integrator ``etd2`` against closed forms, a tight reference and rk4.

References: the closed-form response of a damped oscillator (the linear part is integrated
exactly, at any step); Radau at rtol 1e-12 on nonlinear closed loops (order 2 in the step);
and the explicit rk4, which diverges at the same step on a flexible model."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from umsctl.exceptions import ParameterError
from umsctl.simulation.fixed_step import ETD2, phi_functions
from umsctl.simulation.runner import build_controller, build_plant, design_plant, initial_state, reference_from_spec
from umsctl.simulation.scenario import ScenarioError, load_scenario
from umsctl.simulation.simulator import SimulationSettings, simulate

SIMS = Path(__file__).resolve().parents[2] / "sims"


def _oscillator(omega: float, zeta: float, force: float):
    """x'' + 2 zeta omega x' + omega^2 x = force, as (rhs, jacobian, closed-form solution from (1, 0))."""
    A = np.array([[0.0, 1.0], [-omega ** 2, -2.0 * zeta * omega]])
    b = np.array([0.0, force])
    wd = omega * np.sqrt(1.0 - zeta ** 2)
    x_eq = force / omega ** 2

    def exact(t):
        c = 1.0 - x_eq
        decay = np.exp(-zeta * omega * t)
        x = x_eq + c * decay * (np.cos(wd * t) + zeta * omega / wd * np.sin(wd * t))
        v = -c * decay * omega ** 2 / wd * np.sin(wd * t)
        return np.array([x, v])
    return (lambda t, y: A @ y + b), (lambda t, y: A), exact


@pytest.mark.parametrize("omega_h", [0.1, 10.0, 300.0])
def test_linear_modes_keep_frequency_and_damping_at_any_step(omega_h):
    omega, zeta = 500.0, 1e-3  # a lightly damped flexible mode, 500 rad/s, with a constant load
    rhs, jac, exact = _oscillator(omega, zeta, force=2.0e3)
    h = omega_h / omega
    stepper = ETD2(rhs, jac, jacobian_every=1000)
    y, t = np.array([1.0, 0.0]), 0.0
    f = rhs(t, y)
    for _ in range(200):
        y = stepper.step(t, y, f, h)
        t += h
        f = rhs(t, y)
    scale = np.array([1.0, omega])
    assert np.max(np.abs(y - exact(t)) / scale) < 1e-9
    assert stepper.jacobians == 1


def test_phi_functions_match_their_series():
    # phi_j(Z) = sum_k Z^k / (k + j)!, converging fast for |Z| ~ 0.5 (a rigid mode included: Z singular)
    Z = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -0.2, -0.5]])
    powers = [np.linalg.matrix_power(Z, k) for k in range(30)]
    series = [sum(P / math.factorial(k + j) for k, P in enumerate(powers)) for j in range(3)]
    for computed, expected in zip(phi_functions(Z), series):
        np.testing.assert_allclose(computed, expected, rtol=0, atol=1e-14)


def _closed_loop(name: str, label: str, t_final: float, **settings):
    path = SIMS / name
    scenario = load_scenario(path)
    scenario = replace(scenario, settings=replace(scenario.settings, t_final=t_final, **settings))
    plant = build_plant(scenario.plant, path)
    design = design_plant(plant, scenario.plant.coordinates, path)
    reference = reference_from_spec(scenario.reference, design, t_final, path)
    controller = build_controller(scenario, scenario.controller(label), design, reference)
    x0 = initial_state(scenario, design).reshape(-1, 2)
    to_plant = getattr(design, "to_base", lambda x: x)
    return plant, controller, to_plant(x0[:, 0]), to_plant(x0[:, 1]), scenario.settings


def _error(run, reference) -> float:
    y, y_ref = np.hstack([run.q, run.v]), np.hstack([reference.q, reference.v])
    return float(np.max(np.abs(y - y_ref)) / np.max(np.abs(y_ref)))


def test_second_order_on_a_nonlinear_closed_loop():
    # the damped Pendubot under LQR from its 0.1 rad tilt: a chain, nonlinear, generic path
    plant, controller, q0, v0, s = _closed_loop("pendubot.toml", "LQR", 1.0)
    reference = simulate(plant, controller, q0, v0, replace(s, integrator="radau", rtol=1e-12, atol=1e-14))
    errors = [_error(simulate(plant, controller, q0, v0, replace(s, integrator="etd2", dt=dt)), reference)
              for dt in (2e-3, 1e-3)]
    assert errors[1] < 1e-4
    assert 3.0 < errors[0] / errors[1] < 6.5  # order 2: halving the step divides the error by 4


def test_steps_beyond_the_flexible_modes_stay_stable_and_accurate():
    # table1 link, N = 4: modes up to 15,000 rad/s under LQR; h = 1 ms is 15 periods of the top mode
    path = SIMS / "paper_regulation.toml"
    scenario = load_scenario(path)
    plant = build_plant(replace(scenario.plant, variant="table1", n_modes=4), path)
    from umsctl.controllers.registry import make_controller
    from umsctl.paper import tip_coordinates
    from umsctl.trajectories import Regulation
    tip = tip_coordinates(plant)
    x_d = np.zeros(6)
    x_d[:2] = np.pi / 2, np.pi / 4
    lqr = make_controller("lqr", tip, Regulation(x_d, tip.names), None, None,
                          Q=[1.0, 0.1, 0.5, 0.05] + [100.0, 2.0] * 4, R=0.1)
    q0 = v0 = np.zeros(6)
    s = SimulationSettings(t_final=0.5, output_rate=1000)
    fine = simulate(plant, lqr, q0, v0, replace(s, integrator="rk45", rtol=1e-10, atol=1e-12))
    exp = simulate(plant, lqr, q0, v0, replace(s, integrator="etd2", dt=1e-3))
    explicit = simulate(plant, lqr, q0, v0, replace(s, integrator="rk4", dt=1e-3))
    assert explicit.diverged and not exp.diverged
    rigid = [0, 1]
    err = np.max(np.abs(exp.q[:, rigid] - fine.q[:, rigid])) / np.max(np.abs(fine.q[:, rigid]))
    assert err < 2e-3
    assert np.max(np.abs(exp.q[-1] - fine.q[-1])) < 1e-5


def test_sample_and_hold_with_etd2_matches_an_adaptive_run():
    # the LQR designed in discrete time for the 2 kHz rate (the continuous design diverges sampled)
    plant, controller, q0, v0, s = _closed_loop("paper_regulation.toml", "LQR", 0.2, control_rate=2000.0)
    reference = simulate(plant, controller, q0, v0, replace(s, integrator="lsoda", rtol=1e-11, atol=1e-13))
    run = simulate(plant, controller, q0, v0, replace(s, integrator="etd2", dt=1e-4))
    assert not run.diverged
    assert _error(run, reference) < 1e-5


@pytest.mark.parametrize("value", [0, -3, 1.5, True])
def test_jacobian_every_must_be_a_positive_integer(value):
    with pytest.raises(ParameterError, match="jacobian_every must be an integer >= 1"):
        SimulationSettings(integrator="etd2", jacobian_every=value)


def test_scenario_refuses_a_bad_jacobian_every(tmp_path):
    text = (SIMS / "paper_regulation.toml").read_text().replace("[simulation]", "[simulation]\njacobian_every = 0.5")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=r"jacobian_every.*must be int"):
        load_scenario(path)

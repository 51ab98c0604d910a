"""The compiled closed loop against the generic path (scipy's RK45 driven from Python).

The two compute the same steps with different rounding (closed-form rigid dynamics against
``pin.aba``, loops against BLAS dots), so where a step's error norm is borderline (at a
saturation or boundary-layer kink) they may decide it differently; at rtol 1e-11 such a split
moves the trajectory by far less than the 1e-9 relative the tests demand."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from umsctl.controllers.registry import make_controller
from umsctl.paper import tip_coordinates
from umsctl.plant import load_plant
from umsctl.simulation.compiled import compiled_loop
from umsctl.simulation.simulator import SimulationSettings, choose_integrator, simulate
from umsctl.trajectories import Regulation


def _plant_and_reference(plane: str):
    plant = load_plant("sflfjm", variant="paper", n_modes=2, plane=plane)
    tip = tip_coordinates(plant)
    return plant, tip, Regulation(np.array([np.pi / 2, np.pi / 4, 0.0, 0.0]), tip.names)


@pytest.fixture(scope="module")
def horizontal():
    return _plant_and_reference("horizontal")


def _both(plant, controller, q0, v0, settings):
    fast = simulate(plant, controller, q0, v0, replace(settings, compiled=True))
    slow = simulate(plant, controller, q0, v0, replace(settings, compiled=False))
    return fast, slow


def _assert_same(fast, slow, rel=1e-9):
    # the same steps up to an occasional borderline accept/reject decided by rounding
    assert abs(fast.n_evaluations - slow.n_evaluations) <= 0.01 * slow.n_evaluations
    np.testing.assert_array_equal(fast.t, slow.t)
    for a, b in ((fast.q, slow.q), (fast.v, slow.v)):
        assert np.max(np.abs(a - b)) <= rel * np.max(np.abs(b))
    # the torque is the law on the stored state: its gains (LQR's up to 1e3 N m s/rad) amplify
    # the state's 1e-11 difference
    assert np.max(np.abs(fast.tau - slow.tau)) <= 100 * rel * np.max(np.abs(slow.tau))
    assert (fast.diverged, fast.reason) == (slow.diverged, slow.reason)


@pytest.mark.parametrize("kind,limit,rel", [("pd", None, 1e-9), ("lqr", None, 1e-9), ("lqr", 2.0, 3e-9),
                                            ("smc", None, 1e-9)])
def test_compiled_loop_follows_the_generic_rk45(horizontal, kind, limit, rel):
    # rel: with saturation the step that straddles a kink is accepted or rejected by rounding;
    # on a Haswell machine the two paths split there (6 evaluations apart), which moves the rotor
    # rate by 1.3e-9 of its largest value (the positions by 1.2e-12); elsewhere they did not split
    plant, tip, reference = horizontal
    controller = make_controller(kind, tip, reference, "paper")
    settings = SimulationSettings(t_final=0.4, integrator="rk45", output_rate=500, torque_limit=limit,
                                  rtol=1e-11, atol=1e-13)
    assert compiled_loop(plant, controller, settings) is not None
    q0, v0 = np.array([0.1, -0.05, 1e-4, 0.0]), np.zeros(4)
    _assert_same(*_both(plant, controller, q0, v0, settings), rel=rel)


def test_compiled_loop_with_gravity_vertical_plane():
    plant, tip, _ = _plant_and_reference("vertical")
    # LQR about the upright arm (theta_L = pi/2 holds against gravity with tau0)
    reference = Regulation(np.array([np.pi, np.pi / 2, 0.0, 0.0]), tip.names)
    controller = make_controller("lqr", tip, reference, "paper")
    settings = SimulationSettings(t_final=0.3, integrator="rk45", output_rate=500, rtol=1e-11, atol=1e-13)
    assert compiled_loop(plant, controller, settings) is not None
    q0 = tip.to_base(np.array([np.pi - 0.1, np.pi / 2 - 0.1, 0.0, 0.0]))
    fast, slow = _both(plant, controller, q0, np.zeros(4), settings)
    _assert_same(fast, slow)
    assert abs(fast.tau[0, 0]) > 0.1  # gravity is felt (tau0 and the feedback)


def test_compiled_loop_reports_the_same_divergence(horizontal):
    plant, tip, reference = horizontal
    controller = make_controller("pd", tip, reference, "paper", sign="as_printed")  # positive feedback
    settings = SimulationSettings(t_final=2.0, integrator="rk45", output_rate=200, max_state_norm=50.0,
                                  rtol=1e-11, atol=1e-13)
    fast, slow = _both(plant, controller, np.zeros(4), np.zeros(4), settings)
    assert fast.diverged and "norm" in fast.reason
    # the stop is at a step end; step sizes follow error estimates whose rounding differs
    assert fast.t_diverged == pytest.approx(slow.t_diverged, rel=1e-8)
    _assert_same(fast, slow)


def test_which_loops_are_compiled(horizontal):
    plant, tip, reference = horizontal
    lqr = make_controller("lqr", tip, reference, "paper")
    assert compiled_loop(plant, lqr, SimulationSettings(control_rate=1000.0)) is None   # sample-and-hold
    assert compiled_loop(plant, make_controller("backstepping", tip, reference, "paper"), SimulationSettings()) is None
    pendubot = load_plant("pendubot")   # a chain: joint2 rides on link 1, no closed form
    chain = make_controller("lqr", pendubot, Regulation(np.zeros(2), pendubot.names),
                            Q=[10.0, 1.0, 100.0, 1.0], R=1e3)
    assert compiled_loop(pendubot, chain, SimulationSettings()) is None
    y0 = np.zeros(8)
    assert choose_integrator(plant, lqr, y0, SimulationSettings()) == "rk45"
    assert choose_integrator(plant, lqr, y0, SimulationSettings(compiled=False)) == "lsoda"

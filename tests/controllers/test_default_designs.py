"""Default designs on robots the defaults were never tuned on, the z-gain rule, the loop margin
recorded along a run, discrete-time LQR, and gains as a schema."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from umsctl.controllers.backstepping.auto import z_gains
from umsctl.controllers.lqr import LQRController
from umsctl.controllers.registry import DesignContext, gain_names, make_controller
from umsctl.controllers.report import gain_table
from umsctl.exceptions import ParameterError
from umsctl.plant import linearize, load_plant
from umsctl.simulation.simulator import SimulationSettings, simulate
from umsctl.trajectories import Regulation

DATA = Path(__file__).parent / "data"
START = np.array([0.0, 0.0, 0.1, 0.0])          # (actuated, rate, pendulum 0.1 rad, rate)


def _state_error(r, q_d):
    return np.linalg.norm(np.hstack([r.q - q_d, r.v]), axis=1)


@pytest.mark.parametrize("urdf", ["ip02_short.urdf", "rotpen.urdf"])
@pytest.mark.parametrize("name", ["backstepping", "lqr"])
def test_defaults_converge_on_robots_written_from_datasheets(urdf, name):
    """No gains: from a 0.1 rad tilt the state error ends within 2 % of its start in 15 s
    (URDFs in tests/controllers/data with other masses and lengths than the bundled robots)."""
    plant = load_plant(str(DATA / urdf))
    q_d = np.zeros(2)
    c = make_controller(name, plant, Regulation(q_d, plant.names), None, DesignContext(None, START))
    r = simulate(plant, c, START[0::2], START[1::2],
                 SimulationSettings(t_final=15.0, rtol=1e-7, atol=1e-9, output_rate=20, max_state_norm=1e3))
    err = _state_error(r, q_d)
    assert not r.diverged and err[-1] <= 0.02 * err[0]
    if name == "backstepping":
        assert c.loop_margin_seen >= 0.1           # the check run's floor held along the real run


@pytest.mark.slow
def test_default_backstepping_converges_on_the_damped_pendubot():
    """No gains, the bundled Pendubot with its shipped joint damping (sims/pendubot.toml's start):
    T = 1 s leaves no stabilising K (design_gain raises), the designed time constant does; the
    state error ends within 2 % of its start in 15 s, with |1 - K b| >= 0.1 along the run
    (about 60 s: the auto design's check runs)."""
    plant = load_plant("pendubot")
    q_d = np.zeros(2)
    c = make_controller("backstepping", plant, Regulation(q_d, plant.names), None, DesignContext(None, START))
    d = c.design()
    assert c.T != 1.0 and 0.01 <= c.T <= 10.0
    assert max(re for re, _ in d["internal_eigenvalues"]) < 0.0
    r = simulate(plant, c, START[0::2], START[1::2],
                 SimulationSettings(t_final=15.0, rtol=1e-8, atol=1e-10, output_rate=20, max_state_norm=1e3))
    err = _state_error(r, q_d)
    assert not r.diverged and err[-1] <= 0.02 * err[0]
    assert c.loop_margin_seen >= 0.1


def test_z_gains_place_a_triple_pole():
    """c1, c2, lambda of z_gains give Eq. 21's z-dynamics the characteristic polynomial (s + w)^3."""
    for w in (0.8, 2.0, 17.0, 300.0):
        c1, c2, lam = z_gains(w)
        A = np.array([[0, 1, 0], [-lam, -c1, 1], [0, -1, -c2]], dtype=float)
        np.testing.assert_allclose(np.poly(A), [1, 3 * w, 3 * w * w, w ** 3], rtol=1e-9)
    with pytest.raises(ParameterError, match="triple z-pole"):
        z_gains(0.5)


def test_loop_margin_is_the_smallest_one_minus_K_b_of_the_run():
    """loop_margin_seen is the minimum of 1 - K b over every evaluation: below the minimum over
    the stored samples recomputed from diagnostics (b from Omega' = a + b u), and close to it."""
    plant = load_plant("cartpole")
    c = make_controller("backstepping", plant, Regulation(np.zeros(2), plant.names), K=-0.8, c1=5.0, c2=5.0,
                        lam=5.0)
    assert c.K.shape == (1, 1) and c.K[0, 0] == -0.8          # a scalar is the 1x1 K
    r = simulate(plant, c, START[0::2], START[1::2], SimulationSettings(t_final=2.0, output_rate=500))
    seen = c.loop_margin_seen
    sampled = [abs(1.0 - float(c.K[0] @ c.diagnostics(t, q, v, xi).b[:, 0]))
               for t, q, v, xi in zip(r.t, r.q, r.v, r.xi)]
    assert seen <= min(sampled) + 1e-12 and seen == pytest.approx(min(sampled), rel=0.05)
    assert c.design()["min_abs_det_I_minus_K_b_seen"] == seen


def _dare_by_iteration(Phi, Gamma, Q, R, steps=200000):
    """Discrete LQR by value iteration of the Riccati recursion (no scipy solver)."""
    X = Q.copy()
    for _ in range(steps):
        K = np.linalg.solve(R + Gamma.T @ X @ Gamma, Gamma.T @ X @ Phi)
        X_new = Q + Phi.T @ X @ (Phi - Gamma @ K)
        if np.max(np.abs(X_new - X)) <= 1e-12 * np.max(np.abs(X)):
            return K
        X = X_new
    return K


def test_discrete_lqr_is_the_zoh_dare_solution():
    """With a sample time the gain is the discrete LQR of the zero-order-hold model: Phi, Gamma
    from a truncated power series of the augmented exponential, K by Riccati value iteration."""
    plant = load_plant("cartpole")
    T = 0.01
    c = LQRController(plant, np.zeros(2), context=DesignContext(T))
    lin = linearize(plant, np.zeros(2)).interleaved()
    A, B = lin.A, lin.B
    Phi, Gamma, term = np.eye(4), np.zeros((4, 1)), np.eye(4)
    for k in range(1, 30):                                  # e^{AT} and int_0^T e^{As} ds B
        Gamma = Gamma + term @ B * T / k
        term = term @ A * T / k
        Phi = Phi + term
    K = _dare_by_iteration(Phi, Gamma, np.eye(4), np.eye(1))
    np.testing.assert_allclose(c.K, K, rtol=1e-6)
    z = np.linalg.eigvals(Phi - Gamma @ K)
    np.testing.assert_allclose(np.sort_complex(c.poles), np.sort_complex(np.log(z.astype(complex)) / T), rtol=1e-6)
    cont = LQRController(plant, np.zeros(2), discrete=False, context=DesignContext(T))
    assert cont.sample_time is None and not np.allclose(cont.K, c.K, rtol=1e-3)
    with pytest.raises(ParameterError, match="discrete must be true or false"):
        LQRController(plant, np.zeros(2), discrete="yes")


def test_default_lqr_is_unit_weights():
    """No gains: Q = I, R = 1 (SI), and the gain solves that Riccati equation (residual ~ 0)."""
    plant = load_plant("pendubot")
    c = make_controller("lqr", plant, Regulation(np.zeros(2), plant.names))
    assert np.array_equal(c.Q, np.eye(4)) and c.R[0, 0] == 1.0
    A, B, X = c.A, c.B, c.X
    residual = A.T @ X + X @ A - X @ B @ B.T @ X + np.eye(4)
    assert np.max(np.abs(residual)) < 1e-8 * np.max(np.abs(X))


@pytest.mark.parametrize("name", ["backstepping", "backstepping-published", "lqr", "pd", "smc"])
def test_gain_table_lists_exactly_the_factory_keywords(name):
    """The schema's keys are the factories' keyword-only parameters (lam shown as lambda), each
    with a unit and a description."""
    rows = gain_table(name)
    keys = ["lam" if r["key"] == "lambda" else r["key"] for r in rows]
    assert keys == list(gain_names(name))
    assert all(r["unit"] and r["description"] for r in rows)
    assert "context" not in keys


def test_design_options_are_gains():
    """margin and max_gain reach the K design; a bad method is a one-line error."""
    plant = load_plant("cartpole")
    ref = Regulation(np.zeros(2), plant.names)
    c = make_controller("backstepping", plant, ref, method="abscissa", margin=0.3, c1=2.0, c2=5.0, lam=5.0)
    M = plant.mass_matrix(np.zeros(2))
    g0 = -M[1, 0] / M[1, 1]
    assert abs(1.0 - c.K[0, 0] * g0) == pytest.approx(0.3, abs=1e-3)
    with pytest.raises(ParameterError, match=r"no K with \|K_ij\| <= 0.1"):
        make_controller("backstepping", plant, ref, method="abscissa", max_gain=0.1)
    with pytest.raises(ParameterError, match="method must be one of auto, abscissa"):
        make_controller("backstepping", plant, ref, method="fast")


def test_paper_lqr_at_1_khz_needs_the_discrete_design():
    """The paper's LQR (Eq. 49) sampled at 1 kHz: the continuous design diverges, the discrete
    ZOH design converges; the continuous design's fastest pole breaks |lambda| T_s <= 0.5."""
    from umsctl.controllers.report import continuous_eigenvalues, sample_rate_warning
    from umsctl.paper import PAPER_XD, tip_coordinates

    plant = load_plant("sflfjm", n_modes=2)
    tip = tip_coordinates(plant)
    ref = Regulation(np.array(PAPER_XD[0::2]), tip.names)
    settings = SimulationSettings(t_final=0.5, control_rate=1000.0, output_rate=1000)
    runs = {}
    for discrete in (False, True):
        c = make_controller("lqr", tip, ref, "paper", DesignContext(1e-3), discrete=discrete)
        runs[discrete] = (c, simulate(plant, c, np.zeros(4), np.zeros(4), settings))
    cont, r_cont = runs[False]
    assert r_cont.diverged and r_cont.t_diverged < 0.05
    assert not runs[True][1].diverged
    assert sample_rate_warning("LQR", continuous_eigenvalues(cont.design()), 1e-3) is not None
    assert sample_rate_warning("LQR", continuous_eigenvalues(runs[True][0].design()), 1e-3) is None

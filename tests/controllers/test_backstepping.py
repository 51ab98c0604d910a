"""Block backstepping (Eq. 5-22) against independent references.

* On plants that realise u (the SFLFJM with q_x = q_r; the Pendubot; the two-input design model
  of the published configuration) the simulated closed loop follows the linear z-dynamics of
  Eq. 21, compared with the matrix exponential, and V of Eq. 22 never increases.
* Omega_dot equals a central difference of Omega along the true motion.
* The linearised closed loop's eigenvalues are those of Eq. 21 plus the internal dynamics.
* The published configuration diverges on the real single-torque plant.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from umsctl.controllers.backstepping import BlockBackstepping, design_gain, internal_dynamics
from umsctl.controllers.registry import make_controller
from umsctl.exceptions import ClassificationError, ModelError, ParameterError
from umsctl.paper import tip_coordinates
from umsctl.plant import load_plant
from umsctl.plant.coordinates import TransformedPlant
from umsctl.plant.loading import example_robot_data_urdf
from umsctl.simulation.simulator import SimulationSettings, simulate
from umsctl.trajectories import Reference, Regulation
from umsctl.ums import UMSForm

Q_D = np.array([np.pi / 2, np.pi / 4, 0.0, 0.0])              # Section 5's set point (q_r coordinates)


class Sines(Reference):
    """q_d = offset + A sin(w t) per coordinate; not consistent with Eq. 6 (Eq. 21 holds anyway)."""

    def __init__(self, names, offset, amplitude, omega):
        self.names, self.n = tuple(names), len(names)
        self.o, self.A, self.w = (np.asarray(x, dtype=float) for x in (offset, amplitude, omega))

    def derivatives(self, t):
        A, w = self.A, self.w
        s, c = np.sin(w * t), np.cos(w * t)
        return self.o + A * s, A * w * c, -A * w ** 2 * s, -A * w ** 3 * c


@cache
def sflfjm(variant="paper", plane="horizontal"):
    return load_plant("sflfjm", variant=variant, plane=plane)


@cache
def pendubot():
    return load_plant(str(example_robot_data_urdf("double_pendulum", "double_pendulum.urdf")), actuated=["joint1"])


@cache
def two_input():
    base = load_plant("sflfjm", actuated=["theta_J", "theta_L"])
    tip = tip_coordinates(sflfjm())
    return base, TransformedPlant(base, tip.T, tip.names)


def sflfjm_tracking(T=1.0):
    tip = tip_coordinates(sflfjm())
    ref = Sines(tip.names, Q_D, [0.2, 0.05, 1e-3, -1e-4], [3.0, 2.0, 5.0, 7.0])
    return make_controller("backstepping", tip, ref, method="abscissa", T=T), sflfjm(), np.zeros(9), 0.2


def pendubot_tracking(T=1.0):
    plant = pendubot()
    ref = Sines(plant.names, [np.pi, 0.0], [0.3, 0.1], [2.0, 3.0])    # hanging down, q = 0 is upright
    K = design_gain(UMSForm(plant), np.array([np.pi, 0.0]), T=T).K
    c = BlockBackstepping(plant, ref, K=K, c1=5.0, c2=3.0, lam=1.0, T=T)
    return c, plant, np.array([np.pi + 0.3, -0.1, 0.0, 0.0, 0.0]), 2.0


def two_input_published():
    base, design = two_input()
    c = BlockBackstepping(design, Regulation(Q_D, design.names), external=["q_r", "theta_L"])
    return c, base, np.zeros(10), 4e-4                         # internal eigenvalue +2.5e4 1/s: short


CASES = {"sflfjm q_x=q_r (decoupled)": sflfjm_tracking, "pendubot (g, D(g) != 0)": pendubot_tracking,
         "two-input published partition": two_input_published,
         # the output e1 + T (e2 - g e4) with T != 1 s (reading R9), on both evaluation paths
         "sflfjm decoupled, T = 0.2 s": lambda: sflfjm_tracking(0.2),
         "pendubot, T = 0.3 s": lambda: pendubot_tracking(0.3)}


def closed_loop(c, plant):
    n = plant.n

    def rhs(t, y):
        tau, xi_dot = c.evaluate(t, y[:n], y[n:2 * n], y[2 * n:])
        return np.concatenate([y[n:2 * n], plant.forward_dynamics(y[:n], y[n:2 * n], tau), xi_dot])
    return rhs


@cache
def trajectory(case):
    c, plant, y0, T = CASES[case]()
    sol = solve_ivp(closed_loop(c, plant), (0.0, T), y0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    return c, plant, sol, T


@pytest.mark.parametrize("case", CASES)
def test_closed_loop_follows_eq21_and_V_never_increases(case):
    c, plant, sol, T = trajectory(case)
    assert c.form.realisable
    n, ts = plant.n, np.linspace(0.0, T, 41)
    Z, V = [], []
    for t in ts:
        y = sol.sol(t)
        d = c.diagnostics(t, y[:n], y[n:2 * n], y[2 * n:])
        Z.append(np.concatenate([d.chi, d.z1, d.z2]))
        V.append(d.V)
    Z = np.array(Z)
    linear = np.array([expm(c.z_dynamics() * t) @ Z[0] for t in ts])
    scale = np.max(np.abs(Z))
    assert scale > 1.0
    assert np.max(np.abs(Z - linear)) <= 1e-8 * scale
    assert np.all(np.diff(V) <= 1e-12 * V[0]) and V[-1] < V[0]


@pytest.mark.parametrize("case", CASES)
def test_omega_dot_is_the_time_derivative_of_omega(case):
    """Central difference of Omega along (t + s, q + s v + s^2 a / 2, v + s a), a the plant's."""
    c, plant, sol, T = trajectory(case)
    n, h = plant.n, 1e-6 * T
    for t in np.linspace(0.1 * T, T, 4):
        y = sol.sol(t)
        q, v, xi = y[:n], y[n:2 * n], y[2 * n:]
        d = c.diagnostics(t, q, v, xi)
        a = plant.forward_dynamics(q, v, d.tau)
        fd = (c.omega(t + h, q + h * v + 0.5 * h * h * a, v + h * a)
              - c.omega(t - h, q - h * v + 0.5 * h * h * a, v - h * a)) / (2 * h)
        np.testing.assert_allclose(d.omega_dot, fd, rtol=1e-6, atol=1e-6 * np.max(np.abs(fd)))


def test_torque_realises_u_and_u_solves_eq20():
    """Eq. 2 inside the controller: the plant's q_x_ddot is the u of Eq. 20."""
    for case in ("sflfjm q_x=q_r (decoupled)", "pendubot (g, D(g) != 0)"):
        c, plant, sol, T = trajectory(case)
        n = plant.n
        y = sol.sol(0.5 * T)
        d = c.diagnostics(0.5 * T, y[:n], y[n:2 * n], y[2 * n:])
        a = plant.forward_dynamics(y[:n], y[n:2 * n], d.tau)
        a_design = np.linalg.solve(getattr(c.design_plant, "T", np.eye(n)), a)
        np.testing.assert_allclose(a_design[c.form.ix], d.u, rtol=1e-9)
        # Eq. 20 holds with the u it returns inside Omega_dot (no stale u)
        u_d = c.reference.derivatives(0.5 * T)[2][c.form.ix]
        eq20 = (-(1 - c.c1 ** 2 + c.lam) * d.z1 - (c.c1 + c.c2) * d.z2 + c.lam * c.c1 * d.chi + u_d
                + c.K @ (d.a + d.b @ d.u))
        np.testing.assert_allclose(d.u, eq20, rtol=1e-10)
        if case.startswith("pendubot"):
            assert abs((c.K @ d.b)[0, 0]) > 0.1                # Omega_dot depends on u: a real loop


def test_published_configuration_diverges_on_the_real_plant():
    plant = sflfjm()
    c = make_controller("backstepping-published", tip_coordinates(plant), Regulation(Q_D, tip_coordinates(plant).names))
    assert (c.form.external, c.form.shape) == (("q_r", "theta_L"), ("delta1", "delta2"))
    assert (c.c1, c.c2, c.lam) == (300.0, 0.9, 0.3) and np.array_equal(c.K, 10.0 * np.eye(2))
    assert not c.form.realisable
    J = closed_loop_jacobian(c, plant, tip_coordinates(plant).to_base(Q_D))
    growth = np.max(np.linalg.eigvals(J).real)
    assert 1000.0 < growth < 1100.0                            # measured +1061.5 1/s
    r = simulate(plant, c, np.zeros(4), np.zeros(4),
                 SimulationSettings(t_final=0.03, integrator="rk4", dt=2e-5, output_rate=5e4))
    assert r.diverged and 0.008 < r.t_diverged < 0.02          # measured 12.8 ms (LSODA)


def test_published_internal_dynamics_are_unstable_even_with_two_inputs():
    """The design model realises u, but no k in [-100, 100] gives stable internal dynamics."""
    _, design = two_input()
    form = UMSForm(design, ["q_r", "theta_L"])
    abscissa = [np.max(np.linalg.eigvals(internal_dynamics(form, Q_D, k * np.eye(2))).real)
                for k in np.linspace(-100.0, 100.0, 401) if k != 0.0]
    assert min(abscissa) > 0.0
    assert np.max(np.linalg.eigvals(internal_dynamics(form, Q_D, 10.0 * np.eye(2))).real) > 2e4


def closed_loop_jacobian(c, plant, q_eq):
    """Central-difference Jacobian of the closed loop (q, v, chi) at rest at q_eq."""
    n = plant.n
    f = closed_loop(c, plant)
    x0 = np.concatenate([q_eq, np.zeros(n + c.nx)])
    J = np.empty((x0.size, x0.size))
    for j in range(x0.size):
        e = np.zeros(x0.size)
        e[j] = 1e-7
        J[:, j] = (f(0.0, x0 + e) - f(0.0, x0 - e)) / 2e-7
    return J


@pytest.mark.parametrize("variant", ["paper", "table1"])
def test_closed_loop_eigenvalues_are_eq21_plus_internal_dynamics(variant):
    """With a K whose internal eigenvalues are simple (the designed K makes some nearly coincide,
    which makes them too sensitive to compare with a finite-difference Jacobian)."""
    plant = sflfjm(variant)
    tip = tip_coordinates(plant)
    c = make_controller("backstepping", tip, Regulation(Q_D, tip.names), K=[-0.04, -0.3, 0.7], method="abscissa")
    J = closed_loop_jacobian(c, plant, tip.to_base(Q_D))
    predicted = np.concatenate([np.linalg.eigvals(c.z_dynamics()),
                                np.linalg.eigvals(internal_dynamics(c.form, Q_D, c.K))])
    measured = np.linalg.eigvals(J)
    assert predicted.size == measured.size == 9
    for lam in predicted:
        assert np.min(np.abs(measured - lam)) <= 1e-5 * max(1.0, abs(lam))


def test_closed_loop_eigenvalues_with_a_time_constant_on_the_damped_pendubot():
    """Output e1 + T e2 with T = 0.08 s on the Pendubot with its shipped joint damping (g, D(g),
    F_v != 0): the finite-difference Jacobian's eigenvalues are Eq. 21's plus internal_dynamics(K, T),
    here stable (T = 1 s leaves no stabilising K on this plant)."""
    plant = load_plant("pendubot")
    c = BlockBackstepping(plant, Regulation(np.zeros(2), plant.names), K=[[-1.18]], T=0.08, c1=5.0, c2=3.0,
                          lam=2.0)
    J = closed_loop_jacobian(c, plant, np.zeros(2))
    internal = np.linalg.eigvals(internal_dynamics(c.form, np.zeros(2), c.K, c.T))
    assert np.max(internal.real) < -3.0                        # -4.07 +- 1.04j
    predicted = np.concatenate([np.linalg.eigvals(c.z_dynamics()), internal])
    measured = np.linalg.eigvals(J)
    assert predicted.size == measured.size == 5
    for lam in predicted:
        assert np.min(np.abs(measured - lam)) <= 1e-5 * max(1.0, abs(lam))
    # T = 1 is the paper's output: the same matrix as the default
    np.testing.assert_array_equal(internal_dynamics(c.form, np.zeros(2), c.K, 1.0),
                                  internal_dynamics(c.form, np.zeros(2), c.K))


def test_designed_time_constant_stabilises_the_damped_pendubot():
    """design_gain over (K, T): stable internal dynamics with the margin, where T = 1 s has none."""
    form = UMSForm(load_plant("pendubot"))
    with pytest.raises(ParameterError, match="no K"):
        design_gain(form, np.zeros(2), T=1.0)
    gd = design_gain(form, np.zeros(2))
    assert gd.abscissa < -1.0 and gd.margin >= 0.5 - 1e-9 and 0.01 <= gd.T <= 10.0
    np.testing.assert_allclose(np.sort_complex(gd.eigenvalues),
                               np.sort_complex(np.linalg.eigvals(internal_dynamics(form, np.zeros(2), gd.K, gd.T))),
                               rtol=1e-9)


def test_gain_design_reports_the_internal_eigenvalues_of_its_K():
    c = make_controller("backstepping", tip_coordinates(sflfjm()), Regulation(Q_D, tip_coordinates(sflfjm()).names),
                        method="abscissa")
    np.testing.assert_allclose(np.sort_complex(c.gain_design.eigenvalues),
                               np.sort_complex(np.linalg.eigvals(internal_dynamics(c.form, Q_D, c.K, c.T))), rtol=1e-9)
    assert c.gain_design.abscissa == np.max(c.gain_design.eigenvalues.real) < 0.0


def test_designed_gain_needs_a_negative_theta_L_entry_and_the_paper_diagonal_fails():
    form = UMSForm(tip_coordinates(sflfjm()))
    gd = design_gain(form, Q_D, T=1.0)                        # the paper's output e1 + e2
    assert gd.K.shape == (1, 3) and gd.K[0, 0] < 0.0
    assert gd.abscissa < -90.0                                 # measured -96.1 1/s
    paper = np.max(np.linalg.eigvals(internal_dynamics(form, Q_D, np.array([[10.0, 0.0, 0.0]]))).real)
    assert paper > 1e3                                        # K = [k, 0, 0], k = 10: unstable
    weak = np.max(np.linalg.eigvals(internal_dynamics(form, Q_D, np.array([[-10.0, 0.0, 0.0]]))).real)
    assert -0.1 < weak < 0.0                                   # a negative k alone: barely stable


def regulation_run(**gains):
    plant = sflfjm()
    tip = tip_coordinates(plant)
    c = make_controller("backstepping", tip, Regulation(Q_D, tip.names), **{"method": "abscissa", **gains})
    r = simulate(plant, c, np.zeros(4), np.zeros(4), SimulationSettings(t_final=5.0, output_rate=100))
    qbar = tip.from_base(r.q.T).T
    deflection = qbar[:, 2:] @ plant.layers[0].integrals.tip  # w(L, t) in m
    return r, qbar - Q_D, deflection


def test_default_single_input_design_settles_within_the_papers_5_s():
    r, err, deflection = regulation_run()
    assert not r.diverged
    assert abs(deflection[-1]) < 1e-5
    assert np.max(np.abs(err[r.t >= 1.0, 0])) < 0.02 * np.pi / 2      # settled (2 %) by 1 s
    assert abs(err[-1, 0]) < 1e-3
    assert np.max(np.abs(r.tau)) < 5.0


def test_papers_c2_settles_slowly():
    """c2 = 0.9: still 1 % off at 5 s (the slow z-mode near -c2); the reason for the default c2 = 5."""
    r, err, _ = regulation_run(c2=0.9)
    assert not r.diverged and 0.01 < abs(err[-1, 0]) < 0.03


@pytest.mark.parametrize("plant_args, ref_coords", [(("paper", "vertical"), "tip"), (("table1", "horizontal"), "tip"),
                                                    (("paper", "horizontal"), "theta")])
def test_decoupled_terms_equal_the_general_formula(plant_args, ref_coords):
    """With m_sx = 0 the evaluator skips the structurally zero terms (g, D(g), M_vv w, d(Mw)/dq);
    forcing the general formula on the same partition gives the same torque and chi_dot."""
    plant = sflfjm(*plant_args)
    design = tip_coordinates(plant) if ref_coords == "tip" else plant
    ref = Sines(design.names, Q_D if ref_coords == "tip" else [np.pi / 4, np.pi / 4, 0, 0],
                [0.2, 0.05, 1e-3, -1e-4], [3.0, 2.0, 5.0, 7.0])
    K = np.array([[-0.06, -0.35, 0.9]])
    fast = make_controller("backstepping", design, ref, K=K, method="abscissa")
    general = make_controller("backstepping", design, ref, K=K, method="abscissa")
    general.decoupled = general._terms.decoupled = False   # route evaluate and the terms to the general formula
    assert fast.decoupled
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = rng.uniform(-1, 1, 4) * [1, 1, 0.01, 0.01], rng.uniform(-3, 3, 4)
        xi, t = rng.uniform(-1, 1, 1), rng.uniform(0, 2)
        for x, y in zip(fast.evaluate(t, q, v, xi), general.evaluate(t, q, v, xi)):
            np.testing.assert_allclose(x, y, rtol=1e-10)


# -- bad input ----------------------------------------------------------------------------------
@pytest.mark.parametrize("gains, message", [
    ({"c1": 0.0}, r"c1 must be finite and > 0, got 0.0"),
    ({"c2": -1.0}, r"c2 must be finite and > 0, got -1.0"),
    ({"lam": float("nan")}, r"lam must be finite and > 0, got nan"),
    ({"c1": "fast"}, r"c1 must be a number, got 'fast'"),
    ({"K": [[1.0, 2.0]]}, r"K must be a finite 1 x 3 matrix .*got shape \(1, 2\)"),
    ({"K": [1.0, np.inf, 0.0]}, r"K must be a finite 1 x 3 matrix"),
    ({"external": ["theta_Q"]}, r"no coordinate named 'theta_Q'"),
    ({"external": []}, r"leaves no external variable"),
    ({"external": ["q_r", "theta_L", "delta1", "delta2"]}, r"leaves no shape variable"),
])
def test_bad_gains_and_partitions(gains, message):
    with pytest.raises(ParameterError, match=message):
        BlockBackstepping(tip_coordinates(sflfjm()), Regulation(Q_D), **gains)


def test_unrealisable_partition_needs_consent():
    with pytest.raises(ClassificationError, match=r"u is not realisable: 2 external variables \(q_r, theta_L\) "
                                                  r"but rank B_x = 1"):
        BlockBackstepping(tip_coordinates(sflfjm()), Regulation(Q_D), external=["q_r", "theta_L"])


def test_reference_in_other_coordinates():
    tip = tip_coordinates(sflfjm())
    with pytest.raises(ParameterError, match=r"reference must be in the design coordinates \(q_r, theta_L"):
        BlockBackstepping(tip, Regulation(Q_D, sflfjm().names))
    with pytest.raises(ParameterError, match="backstepping-published is the paper's design"):
        make_controller("backstepping-published", sflfjm(), Regulation(Q_D, sflfjm().names))
    with pytest.raises(ParameterError, match=r"reference must be in the design coordinates \(q_r, theta_L"):
        make_controller("backstepping", tip, Regulation(Q_D, ["a", "b", "c", "d"]))


def test_singular_m_ss_is_refused(singular_shape):
    with pytest.raises(ParameterError, match=r"m_ss \(the inertia of the shape variables b\) is singular"):
        BlockBackstepping(singular_shape, Regulation([0.0, 0.0]))


def test_registry_errors():
    tip = tip_coordinates(sflfjm())
    ref = Regulation(Q_D, tip.names)
    with pytest.raises(ParameterError, match=r"unknown controller 'bs' \(choose from backstepping"):
        make_controller("bs", tip, ref)
    with pytest.raises(ParameterError, match="'lambda' or as 'lam', not both"):
        make_controller("backstepping", tip, ref, lam=0.3, **{"lambda": 0.3})
    valid = r"K, k, T, c1, c2, lam, external, design_point, method, margin, max_gain, probe"
    with pytest.raises(ParameterError, match=rf"no gain 'gain_x' \(valid: {valid}\)"):
        make_controller("backstepping", tip, ref, gain_x=1.0)
    with pytest.raises(ModelError, match="tip coordinates"):
        make_controller("backstepping-published", pendubot(), Regulation([np.pi, 0.0]))
    c = make_controller("backstepping", tip, ref, **{"lambda": 0.5}, k=10.0, method="abscissa")
    assert c.lam == 0.5 and np.array_equal(c.K, [[10.0, 0.0, 0.0]]) and c.gain_design is None


@pytest.mark.parametrize("T", [0.0, -0.1, float("nan"), "fast"])
def test_output_time_constant_must_be_positive(T):
    plant = load_plant("sflfjm", variant="paper", n_modes=2)
    tip = tip_coordinates(plant)
    reference = Regulation(np.array([np.pi / 2, np.pi / 4, 0.0, 0.0]), tip.names)
    with pytest.raises(ParameterError, match="gain T must be"):
        make_controller("backstepping", tip, reference, "paper", None, T=T)

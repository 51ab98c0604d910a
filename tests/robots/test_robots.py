"""Other Class-II robots (issue 6): each URDF-built plant against its own analytic model.

The references below are closed-form Lagrangian models written from the robots' published
parameters (typed in from the sources cited in the URDFs, not read from them) and from the
kinematics of the URDF's joints, independently of Pinocchio and of umsctl's plant code:

* Pendubot: example-robot-data's ``double_pendulum`` as shipped (its inertial data typed in),
  joint1 actuated; a planar two-link arm turning about x, q = 0 upright.
* Cart-pole: Quanser IP02 cart with the long pendulum (``models/cartpole/ip02.urdf``).
* Furuta pendulum: Quanser QUBE-Servo 2 (``models/furuta/qube_servo2.urdf``).
* SFLFJM in the vertical plane: :class:`~umsctl.plant.analytic_sflfjm.AnalyticSFLFJM`, the
  paper's Appendix (its M and h are compared in tests/test_plant_analytic.py; the
  linearisation is compared here).

Linearisations of the references are complex-step derivatives of their forward dynamics
(exact to rounding), compared with :func:`umsctl.plant.linearize` (Pinocchio's analytic RNEA
derivatives). Errors are norm-wise relative, maximised over seeded random states.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
import scipy.linalg

from umsctl.controllers.lqr import LQRController
from umsctl.paper import tip_coordinates
from umsctl.plant import linearize, load_plant, resolve_model
from umsctl.plant.analytic_sflfjm import PAPER, AnalyticSFLFJM
from umsctl.plant.loading import example_robot_data_urdf
from umsctl.ums import classify

TOL = 1e-10
G = 9.81
STEP = 1e-30  # complex step


class Pendubot:
    """example-robot-data's double_pendulum (typed in from its URDF), joint1 actuated.

    Both joints turn about x; in the (y, z) plane a rotation by q maps (y, z) to
    (y cos q - z sin q, y sin q + z cos q). Link i has mass m_i, centre of mass (y_i, z_i) in
    its frame and ixx_i about it; joint2 sits at p = (0, 0.1) in link1's frame. With
    I_i = ixx_i + m_i (y_i^2 + z_i^2) (about its joint) and
    beta(q2) = m2 (p_z (z2 cos q2 + y2 sin q2) + p_y (y2 cos q2 - z2 sin q2)):
    M11 = I1 + m2 |p|^2 + I2 + 2 beta, M12 = I2 + beta, M22 = I2,
    h1 = beta' (2 v1 v2 + v2^2) + G1 + d v1, h2 = -beta' v1^2 + G2 + d v2, with the gravity of
    V = g (m1 z_c1 + m2 z_c2) and the shipped viscous damping d = 0.05 N m s/rad on both joints.
    """

    names = ("joint1", "joint2")
    B = np.array([[1.0], [0.0]])
    m1, y1, z1, ixx1 = 0.26703, 2.1727e-06, 0.036012, 0.00040827
    m2, y2, z2, ixx2 = 0.33238, 1.9371e-10, 0.10088, 0.0011753
    py, pz = 0.0, 0.1
    d = 0.05

    def _beta(self, q2):
        m2, y2, z2, py, pz = self.m2, self.y2, self.z2, self.py, self.pz
        c, s = np.cos(q2), np.sin(q2)
        return (m2 * (pz * (z2 * c + y2 * s) + py * (y2 * c - z2 * s)),
                m2 * (pz * (-z2 * s + y2 * c) + py * (-y2 * s - z2 * c)))

    def M(self, q):
        I1 = self.ixx1 + self.m1 * (self.y1 ** 2 + self.z1 ** 2)
        I2 = self.ixx2 + self.m2 * (self.y2 ** 2 + self.z2 ** 2)
        beta, _ = self._beta(q[1])
        m11 = I1 + self.m2 * (self.py ** 2 + self.pz ** 2) + I2 + 2 * beta
        return np.array([[m11, I2 + beta], [I2 + beta, I2]])

    def h(self, q, v):
        _, db = self._beta(q[1])
        c1, s1, c12, s12 = np.cos(q[0]), np.sin(q[0]), np.cos(q[0] + q[1]), np.sin(q[0] + q[1])
        g2 = G * self.m2 * (self.y2 * c12 - self.z2 * s12)
        g1 = G * self.m1 * (self.y1 * c1 - self.z1 * s1) + G * self.m2 * (self.py * c1 - self.pz * s1) + g2
        return np.array([db * (2 * v[0] * v[1] + v[1] ** 2) + g1 + self.d * v[0], -db * v[0] ** 2 + g2 + self.d * v[1]])


class CartPole:
    """Quanser IP02 cart and long pendulum (IP01/IP02 SIP user manual, Table 6; IP02 setup).

    Cart mass J_eq = M_c2 + M_w + K_g^2 J_m / r_mp^2 (Quanser's equivalent mass), pendulum
    mass m, pivot to centre l, inertia I about the centre; theta = 0 upright:
    M = [[J_eq + m, m l cos th], [m l cos th, I + m l^2]],
    h = (-m l sin th thd^2, -m g l sin th).
    """

    names = ("cart", "pendulum")
    B = np.array([[1.0], [0.0]])
    Jeq = 0.57 + 0.37 + 3.71 ** 2 * 3.90e-7 / 6.35e-3 ** 2
    m, l, I = 0.230, 0.3302, 7.88e-3

    def M(self, q):
        c = np.cos(q[1])
        return np.array([[self.Jeq + self.m, self.m * self.l * c],
                         [self.m * self.l * c, self.I + self.m * self.l ** 2]])

    def h(self, q, v):
        s = np.sin(q[1])
        return np.array([-self.m * self.l * s * v[1] ** 2, -self.m * G * self.l * s])


class Furuta:
    """Quanser QUBE-Servo 2 rotary pendulum (arm and pendulum as uniform rods).

    Arm about the vertical axis: J0 = m_r L_r^2 / 12 + m_r (L_r / 2)^2 + J_m + J_h. Pendulum
    (pivot at the arm's end, axis along the arm, alpha = 0 upright) with body inertia
    diag(I_x, I_y, I_z) at l = L_p / 2; its body angular velocity is
    (alpha_dot, th_dot sin a, th_dot cos a) and its centre moves at
    (th_dot l s, th_dot L_r - l c alpha_dot, -l s alpha_dot), so
    M11 = J0 + m (L_r^2 + l^2 s^2) + I_y s^2 + I_z c^2, M12 = -m L_r l c, M22 = I_x + m l^2,
    h1 = D' th_dot a_dot + m L_r l s a_dot^2, h2 = -D'/2 th_dot^2 - m g l s,
    D' = 2 (m l^2 + I_y - I_z) s c.
    """

    names = ("arm", "pendulum")
    B = np.array([[1.0], [0.0]])
    mr, Lr, Jm, Jh = 0.095, 0.085, 4.0e-6, 0.6e-6
    m, Lp, Iz = 0.024, 0.129, 1.0e-8

    @property
    def J0(self):
        return self.mr * self.Lr ** 2 / 12 + self.mr * (self.Lr / 2) ** 2 + self.Jm + self.Jh

    def M(self, q):
        l, Ixy = self.Lp / 2, self.m * self.Lp ** 2 / 12
        c, s = np.cos(q[1]), np.sin(q[1])
        m11 = self.J0 + self.m * (self.Lr ** 2 + l ** 2 * s ** 2) + Ixy * s ** 2 + self.Iz * c ** 2
        m12 = -self.m * self.Lr * l * c
        return np.array([[m11, m12], [m12, Ixy + self.m * l ** 2]])

    def h(self, q, v):
        l, Ixy = self.Lp / 2, self.m * self.Lp ** 2 / 12
        c, s = np.cos(q[1]), np.sin(q[1])
        dD = 2 * (self.m * l ** 2 + Ixy - self.Iz) * s * c
        return np.array([dD * v[0] * v[1] + self.m * self.Lr * l * s * v[1] ** 2,
                         -0.5 * dD * v[0] ** 2 - self.m * G * l * s])


class VerticalSFLFJM:
    """The paper variant's Appendix model in the vertical plane (AnalyticSFLFJM's closed forms)."""

    def __init__(self):
        self.ref = AnalyticSFLFJM(PAPER.in_plane("vertical"))
        self.names, self.B = self.ref.names, self.ref.B

    def M(self, q):
        return self.ref._mass(q)

    def h(self, q, v):
        return self.ref._bias(q, v)


@cache
def plant(name: str):
    if name == "sflfjm_vertical":
        return load_plant("sflfjm", variant="paper", plane="vertical")
    return load_plant(name)


REFERENCES = {"pendubot": Pendubot(), "cartpole": CartPole(), "furuta": Furuta()}
ROBOTS = list(REFERENCES)


def _rel(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


def _states(name: str, n: int, count: int, seed: int = 0):
    """Seeded random (q, v, tau): angles in [-pi, pi] rad, the cart in [-0.4, 0.4] m, modal
    amplitudes in [-2e-3, 2e-3] m, rates in [-5, 5] (modal rates [-0.5, 0.5] m/s), tau in [-2, 2]."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        q, v = rng.uniform(-np.pi, np.pi, n), rng.uniform(-5.0, 5.0, n)
        if name == "cartpole":
            q[0] = rng.uniform(-0.4, 0.4)
        if name == "sflfjm_vertical":
            q[2:], v[2:] = rng.uniform(-2e-3, 2e-3, n - 2), rng.uniform(-0.5, 0.5, n - 2)
        out.append((q, v, rng.uniform(-2.0, 2.0, 1)))
    return out


def _analytic_linearisation(ref, q, v, tau):
    """(A, B) of x = (q, v) by complex steps of the reference's forward dynamics."""
    n = len(q)

    def acc(qq, vv, tt):
        return np.linalg.solve(ref.M(qq), ref.B @ tt - ref.h(qq, vv))

    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    for k in range(n):
        e = np.zeros(n, dtype=complex)
        e[k] = 1j * STEP
        A[n:, k] = acc(q + e, v.astype(complex), tau).imag / STEP
        A[n:, n + k] = acc(q.astype(complex), v + e, tau).imag / STEP
    Bl = np.zeros((2 * n, 1))
    Bl[n:, 0] = acc(q.astype(complex), v.astype(complex), tau + 1j * STEP).imag / STEP
    return A, Bl


# -- the plants against their analytic models ------------------------------------------------
@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_bias_and_input_match_the_analytic_model(name):
    p, ref = plant(name), REFERENCES[name]
    assert p.names == ref.names
    np.testing.assert_array_equal(p.B, ref.B)
    err_M = err_h = err_cor = 0.0
    for q, v, _ in _states(name, 2, 30):
        err_M = max(err_M, _rel(p.mass_matrix(q), ref.M(q)))
        err_h = max(err_h, _rel(p.nonlinear_effects(q, v), ref.h(q, v)))
        cor = p.nonlinear_effects(q, v) - p.nonlinear_effects(q, 0 * v)     # velocity terms alone
        err_cor = max(err_cor, _rel(cor, ref.h(q, v) - ref.h(q, 0 * v)))
    assert max(err_M, err_h, err_cor) <= TOL, (err_M, err_h, err_cor)


@pytest.mark.parametrize("name", ROBOTS + ["sflfjm_vertical"])
def test_linearisation_matches_the_analytic_model(name):
    p = plant(name)
    ref = VerticalSFLFJM() if name == "sflfjm_vertical" else REFERENCES[name]
    states = _states(name, p.n, 10, seed=1)
    upright = np.zeros(p.n)
    if name == "sflfjm_vertical":            # arm up: theta_J = theta_L = pi/2, no deflection
        upright[:2] = np.pi / 2
    states.append((upright, np.zeros(p.n), np.zeros(1)))
    err_A = err_B = 0.0
    for q, v, tau in states:
        lin = linearize(p, q, v, tau)
        A, Bl = _analytic_linearisation(ref, q, v, tau)
        err_A, err_B = max(err_A, _rel(lin.A, A)), max(err_B, _rel(lin.B, Bl))
    assert max(err_A, err_B) <= TOL, (err_A, err_B)


@pytest.mark.parametrize(("name", "rate"), [
    ("cartpole", lambda r: math.sqrt(r.m * G * r.l * (r.Jeq + r.m)
                                     / ((r.Jeq + r.m) * (r.I + r.m * r.l ** 2) - (r.m * r.l) ** 2))),
    ("furuta", lambda r: math.sqrt(r.m * G * r.Lp / 2 * (r.J0 + r.m * r.Lr ** 2 + r.Iz)
                                   / ((r.J0 + r.m * r.Lr ** 2 + r.Iz) * (r.m * r.Lp ** 2 / 3)
                                      - (r.m * r.Lr * r.Lp / 2) ** 2))),
])
def test_upright_is_an_unstable_equilibrium_with_the_textbook_rate(name, rate):
    """h(0, 0) = 0 and the open-loop eigenvalues at the top are 0, 0, +-sqrt(m g l J / det M)."""
    p = plant(name)
    np.testing.assert_allclose(p.nonlinear_effects(np.zeros(2), np.zeros(2)), 0.0, atol=1e-15)
    ev = np.sort(np.linalg.eigvals(linearize(p, np.zeros(2)).A).real)
    expected = rate(REFERENCES[name])
    np.testing.assert_allclose(ev, [-expected, 0.0, 0.0, expected], rtol=1e-12, atol=1e-6)


# -- bundled names ------------------------------------------------------------------------------
def test_pendubot_is_example_robot_data_as_shipped_with_joint1_actuated():
    assert resolve_model("pendubot") == example_robot_data_urdf("double_pendulum", "double_pendulum.urdf")
    p = plant("pendubot")
    assert p.input_names == ("joint1",) and p.names == ("joint1", "joint2")
    assert load_plant("pendubot", actuated=["joint2"]).input_names == ("joint2",)


@pytest.mark.parametrize(("name", "urdf"), [("cartpole", "cartpole/ip02.urdf"),
                                            ("furuta", "furuta/qube_servo2.urdf")])
def test_bundled_rigid_robots_resolve_to_models(name, urdf):
    assert resolve_model(name).as_posix().endswith("models/" + urdf)
    assert plant(name).input_names == (plant(name).names[0],)


# -- classification -----------------------------------------------------------------------------
@pytest.mark.parametrize(("name", "a3", "shape"), [
    ("pendubot", False, ("joint2",)),
    ("cartpole", True, ("pendulum",)),
    ("furuta", False, ("pendulum",)),
])
def test_rigid_robots_are_class_ii(name, a3, shape):
    c = classify(plant(name))
    assert (c.class_name, c.shape, c.inertia_coordinates) == ("II", shape, shape)
    assert c.assumptions == {"1": True, "2": True, "3": a3} and c.realisable
    assert (len(c.reasons) == 1 and "Assumption 3" in c.reasons[0]) if not a3 else c.reasons == ()


def test_assumption_3_facts_hold_on_the_analytic_models():
    """The cart's velocity is absent from h; the Furuta arm's and the Pendubot's joint1 rate are not."""
    q, v, dv = np.array([0.1, 0.7]), np.array([0.4, -1.2]), np.array([1.0, 0.0])
    for name, present in (("cartpole", False), ("furuta", True), ("pendubot", True)):
        ref = REFERENCES[name]
        assert (np.max(np.abs(ref.h(q, v + dv) - ref.h(q, v))) > 1e-6) == present


def test_vertical_sflfjm_is_class_iib_in_the_papers_coordinates():
    c = classify(tip_coordinates(plant("sflfjm_vertical")))
    assert (c.class_name, c.external, c.shape) == ("IIb", ("q_r",), ("theta_L", "delta1", "delta2"))
    assert all(c.assumptions.values())


# -- the LQR baseline on a plant without the paper's coordinates --------------------------------
@pytest.mark.parametrize("name", ROBOTS)
def test_lqr_on_a_rigid_robot_is_the_care_solution_of_the_analytic_linearisation(name):
    Q, R = np.array([10.0, 1.0, 100.0, 1.0]), 0.5
    lqr = LQRController(plant(name), np.zeros(2), Q=Q, R=R)
    A, Bl = _analytic_linearisation(REFERENCES[name], np.zeros(2), np.zeros(2), np.zeros(1))
    order = [0, 2, 1, 3]                     # (q1, q1_dot, q2, q2_dot), Eq. 44's order
    A, Bl = A[np.ix_(order, order)], Bl[order]
    X = scipy.linalg.solve_continuous_are(A, Bl, np.diag(Q), np.array([[R]]))
    assert _rel(lqr.K, Bl.T @ X / R) <= 1e-8
    assert np.max(lqr.poles.real) < 0
    # tau_0 holds q = 0: zero for cart-pole and Furuta, the Pendubot's 5.7e-6 N m (its centres of
    # mass are 2e-6 m off the joint axes' vertical plane)
    np.testing.assert_allclose(lqr.tau0, REFERENCES[name].h(np.zeros(2), np.zeros(2))[:1], rtol=1e-9, atol=1e-18)
    tau, _ = lqr.evaluate(0.0, np.array([0.01, -0.02]), np.array([0.1, 0.2]), np.zeros(0))
    np.testing.assert_allclose(tau, lqr.tau0 - lqr.K @ np.array([0.01, 0.1, -0.02, 0.2]), rtol=1e-12)


def test_lqr_on_a_rigid_robot_needs_its_set_point_and_defaults_to_unit_weights():
    from umsctl.exceptions import ParameterError

    with pytest.raises(ParameterError, match=r"desired position must be 2 finite numbers \(cart, pendulum\), got None"):
        LQRController(plant("cartpole"), None, Q=[1, 1, 1, 1])
    with pytest.raises(ParameterError, match=r"Q must be 4 positive finite numbers"):
        LQRController(plant("cartpole"), np.zeros(2), Q=[1, 1])
    lqr = LQRController(plant("cartpole"), np.zeros(2))
    np.testing.assert_array_equal(lqr.Q, np.eye(4))
    # unit weights: the CARE solution with Q = I, R = 1 (checked by its residual, independently of the solver)
    A, B, X = lqr.A, lqr.B, lqr.X
    np.testing.assert_allclose(A.T @ X + X @ A - X @ B @ B.T @ X + np.eye(4), 0, atol=1e-8 * np.abs(X).max())
    assert np.max(lqr.poles.real) < 0


# -- extension elements on another robot's joints ---------------------------------------------
def test_flexible_link_and_spring_apply_to_any_named_fixed_base_revolute_joint(tmp_path):
    """The SFLFJM with its joints renamed, moved and turned by 0.3 rad about z is the same plant
    at absolute angles shifted by 0.3 rad (vertical plane: gravity sees the turn)."""
    text = resolve_model("sflfjm", "paper").read_text(encoding="utf-8")
    pose = '<origin xyz="0 0 0"/><axis xyz="0 0 1"/>'
    assert text.count(pose) == 2
    text = (text.replace(pose, '<origin xyz="0.1 -0.2 0.05" rpy="0 0 0.3"/><axis xyz="0 0 1"/>')
            .replace("theta_J", "motor").replace("theta_L", "shoulder").replace('"link"', '"beam"'))
    path = tmp_path / "renamed.urdf"
    path.write_text(text, encoding="utf-8")
    moved, original = load_plant(str(path), plane="vertical"), plant("sflfjm_vertical")
    assert moved.names == ("motor", "shoulder", "delta1", "delta2") and moved.input_names == ("motor",)
    shift = np.array([0.3, 0.3, 0.0, 0.0])
    for q, v, _ in _states("sflfjm_vertical", 4, 10, seed=3):
        assert _rel(moved.mass_matrix(q), original.mass_matrix(q + shift)) <= TOL
        assert _rel(moved.nonlinear_effects(q, v), original.nonlinear_effects(q + shift, v)) <= TOL


def test_spring_to_the_ground_on_the_cart(tmp_path):
    text = resolve_model("cartpole").read_text(encoding="utf-8")
    path = tmp_path / "sprung.urdf"
    path.write_text(text.replace('<umsctl:actuated joints="cart"/>', '<umsctl:actuated joints="cart"/>\n'
                                 '  <umsctl:spring joint="cart" stiffness="40" rest="0.1"/>'), encoding="utf-8")
    sprung, ref = load_plant(str(path)), CartPole()
    for q, v, _ in _states("cartpole", 2, 10, seed=4):
        assert _rel(sprung.nonlinear_effects(q, v), ref.h(q, v) + np.array([40.0 * (q[0] - 0.1), 0.0])) <= TOL


# -- the command line with URDF paths, bundled names, scenarios and bad input -----------------
def _cli(capsys, *argv: str) -> tuple[int, str, str]:
    from umsctl.__main__ import main

    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


def test_every_command_takes_a_urdf_path(capsys, tmp_path):
    import json

    urdf = resolve_model("cartpole")
    status, out, _ = _cli(capsys, "linearize", urdf, "--json")
    A, _ = _analytic_linearisation(CartPole(), np.zeros(2), np.zeros(2), np.zeros(1))
    assert status == 0 and _rel(np.array(json.loads(out)["A"]), A[np.ix_([0, 2, 1, 3], [0, 2, 1, 3])]) <= TOL
    status, out, _ = _cli(capsys, "modes", urdf, "--json")
    assert status == 0 and json.loads(out)["unstable_modes"] == 1 and json.loads(out)["rigid_modes"] == 1
    status, out, _ = _cli(capsys, "classify", urdf, "--json")
    assert status == 0 and json.loads(out)["class"] == "II"
    status, out, _ = _cli(capsys, "view", example_robot_data_urdf("double_pendulum", "double_pendulum.urdf"),
                          "--actuated", "joint1", "--html", tmp_path / "p.html", "--json")
    assert status == 0 and (tmp_path / "p.html").stat().st_size > 100_000   # the STL meshes are in it
    scenario = resolve_model("cartpole").parents[2] / "sims" / "cartpole.toml"
    text = scenario.read_text(encoding="utf-8").replace('model = "cartpole"', f'model = "{urdf.as_posix()}"')
    (tmp_path / "cartpole_path.toml").write_text(text, encoding="utf-8")
    for command in ("simulate", "compare"):
        status, out, _ = _cli(capsys, command, tmp_path / "cartpole_path.toml", "--t-final", "0.05",
                              "--controller" if command == "simulate" else "--json",
                              "LQR" if command == "simulate" else "--json")
        assert status == 0


SIMS = resolve_model("cartpole").parents[2] / "sims"


@pytest.mark.parametrize("name", ["pendubot", "cartpole", "furuta", "sflfjm_vertical"])
def test_robot_scenarios_run_end_to_end(name, capsys):
    """A 0.1 s compare of each robot scenario: every controller runs (the default backstepping
    design included, whose check run kept |1 - K b| >= 0.1 and which keeps it along this run too);
    LQR's first torque is tau_0 - K x_e(0) of the scenario's own gains."""
    import json

    status, out, _ = _cli(capsys, "compare", SIMS / f"{name}.toml", "--t-final", "0.1", "--json")
    assert status == 0
    results = {r["controller"]: r for r in json.loads(out)["results"]}
    assert not results["backstepping"]["diverged"] and not results["LQR"]["diverged"]
    if name != "sflfjm_vertical":
        default = results["backstepping-default"]   # the damped Pendubot's designs T too (sims/pendubot.toml)
        assert not default["diverged"] and default["design"]["min_abs_det_I_minus_K_b_seen"] >= 0.1
        from umsctl.simulation.scenario import load_scenario

        scenario = load_scenario(SIMS / f"{name}.toml")
        gains = scenario.controller("LQR").gains
        lqr = LQRController(plant(name), np.zeros(2), Q=gains["Q"], R=gains["R"])
        tau0 = lqr.tau0 - lqr.K @ scenario.initial_state
        assert results["LQR"]["peak_torque"] >= abs(float(tau0[0])) > 0.0


def _bad_urdf(tmp_path, name: str, body: str):
    path = tmp_path / f"{name}.urdf"
    inertial = '<inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>'
    joint = ('<joint name="{0}" type="{1}"><parent link="{2}"/><child link="{3}"/><axis xyz="0 0 1"/>'
             '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')
    specs = [j.split() for j in body.split(";")]
    links = "".join(f'<link name="{n}">{inertial}</link>' for n in sorted({s[3] for s in specs}))
    joints = "".join(joint.format(*s) for s in specs)
    path.write_text(f'<robot name="{name}"><link name="base"/>{links}{joints}</robot>', encoding="utf-8")
    return path


@pytest.mark.parametrize(("case", "match"), [
    ("unknown_actuated", "actuated joint 'nope' is not a moving joint of the URDF"),
    ("floating_base", "joint 'free' of type 'floating' is not supported"),
    ("closed_loop", "closed kinematic loop: link 'c' is the child of joints 'j3', 'j4'"),
    ("all_actuated", "the partition leaves no shape variable (external = cart, pendulum)"),
    ("none_actuated", "no actuated joint"),
    ("empty_actuated", "no actuated joint"),
])
def test_bad_input_is_one_line_and_exit_status_2(case, match, capsys, tmp_path):
    double = example_robot_data_urdf("double_pendulum", "double_pendulum.urdf")
    argv = {
        "unknown_actuated": ("classify", "cartpole", "--actuated", "nope"),
        "floating_base": ("classify", _bad_urdf(tmp_path, "f", "free floating base a;j revolute a b"),
                          "--actuated", "j"),
        "closed_loop": ("classify", _bad_urdf(tmp_path, "l", "j1 revolute base a;j2 revolute base b;"
                                                         "j3 revolute a c;j4 revolute b c"), "--actuated", "j1"),
        "all_actuated": ("classify", "cartpole", "--actuated", "cart,pendulum"),
        "none_actuated": ("classify", double),
        "empty_actuated": ("linearize", "cartpole", "--actuated", ""),
    }[case]
    status, out, err = _cli(capsys, *argv)
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("umsctl: error: ") and match in err
    if case in ("floating_base", "closed_loop", "none_actuated"):
        assert str(argv[1]) in err                                   # names the file


def test_all_joints_actuated_is_refused_by_backstepping_not_by_loading():
    from umsctl.controllers.backstepping.factory import make_backstepping
    from umsctl.exceptions import ParameterError
    from umsctl.trajectories import Regulation

    full = load_plant("cartpole", actuated=["cart", "pendulum"])
    assert full.B.shape == (2, 2)                                    # loads, and LQR may use it
    with pytest.raises(ParameterError, match="leaves no shape variable"):
        make_backstepping(full, Regulation(np.zeros(2), full.names), K=[-0.8])


@pytest.mark.parametrize("name", ROBOTS)
def test_backstepping_closed_loop_at_the_top_is_eq21_plus_the_internal_dynamics(name):
    """With the scenario's tuned gains (g != 0): the closed loop's Jacobian at the upright, by
    central differences of (q_dot, forward dynamics under the controller, chi_dot), has
    exactly the eigenvalues of Eq. 21 and of the linearised internal dynamics, all stable except
    on the Pendubot, whose shipped joint damping makes K = -0.7's internal dynamics unstable
    (see test_damping_on_the_pendubots_shape_joint_leaves_no_stabilising_k)."""
    from umsctl.controllers.backstepping import internal_dynamics
    from umsctl.controllers.registry import make_controller
    from umsctl.simulation.scenario import load_scenario
    from umsctl.trajectories import Regulation
    from umsctl.ums import UMSForm

    p = plant(name)
    gains = load_scenario(SIMS / f"{name}.toml").controller("backstepping").gains
    c = make_controller("backstepping", p, Regulation(np.zeros(2), p.names), **dict(gains))

    def field(x):
        tau, chi_dot = c.evaluate(0.0, x[:2], x[2:4], x[4:])
        return np.concatenate([x[2:4], p.forward_dynamics(x[:2], x[2:4], tau), chi_dot])

    J = np.column_stack([(field(1e-7 * e) - field(-1e-7 * e)) / 2e-7 for e in np.eye(5)])
    expected = np.concatenate([np.linalg.eigvals(c.z_dynamics()),
                               np.linalg.eigvals(internal_dynamics(UMSForm(p), np.zeros(2), c.K))])
    got = np.sort_complex(np.linalg.eigvals(J))
    np.testing.assert_allclose(got, np.sort_complex(expected), rtol=1e-5)
    assert (np.max(got.real) < 0) == (name != "pendubot")


def test_damping_on_the_pendubots_shape_joint_leaves_no_stabilising_k(tmp_path):
    """Block backstepping's internal dynamics at the Pendubot's upright with the paper's output
    e1 + e2 (T = 1 s): without the URDF's <dynamics> K = -0.7 stabilises them (docs/robots.md),
    with the shipped damping no K on a 0.04 grid over [-20, 20] does, and design_gain says so;
    with the time constant T designed too, design_gain finds stable ones (about 0.065 s)."""
    import xml.etree.ElementTree as ET

    from umsctl.controllers.backstepping import design_gain, internal_dynamics
    from umsctl.exceptions import ParameterError
    from umsctl.plant import load_description
    from umsctl.plant.pinocchio_plant import PinocchioPlant
    from umsctl.ums import UMSForm

    root = ET.fromstring(resolve_model("pendubot").read_text())
    for joint in root.findall("joint"):
        for dynamics in joint.findall("dynamics"):
            joint.remove(dynamics)
    (tmp_path / "undamped.urdf").write_text(ET.tostring(root, encoding="unicode"))
    undamped = PinocchioPlant(load_description(tmp_path / "undamped.urdf", actuated=["joint1"]))
    assert not undamped.has_dissipation and plant("pendubot").has_dissipation

    def abscissa(form, K):
        return np.max(np.linalg.eigvals(internal_dynamics(form, np.zeros(2), np.array([[K]]))).real)

    assert abscissa(UMSForm(undamped), -0.7) < 0
    damped = UMSForm(plant("pendubot"))
    assert min(abscissa(damped, K) for K in np.arange(-20.0, 20.005, 0.04)) > 0
    with pytest.raises(ParameterError, match="no K with"):
        design_gain(UMSForm(plant("pendubot")), np.zeros(2), T=1.0)
    gd = design_gain(damped, np.zeros(2))
    assert gd.abscissa < 0.0 and 0.03 < gd.T < 0.2


@pytest.mark.parametrize("name", ["cartpole", "furuta"])   # the damped Pendubot has no stabilising K
def test_designed_gain_keeps_its_margin_from_the_singular_gain_and_stabilises(name):
    """design_gain's K on a rigid robot (g0 != 0): sigma_min(1 - K g0) >= 0.5 with g0 from the
    analytic model's M at the upright, on the stable side of the singular gain 1/g0; the closed
    loop with that K (c1 = 2, c2 = 5, lambda = 5) has a central-difference Jacobian at the upright
    with exactly the eigenvalues of Eq. 21 and of internal_dynamics, all stable."""
    from umsctl.controllers.backstepping import internal_dynamics
    from umsctl.controllers.registry import make_controller
    from umsctl.trajectories import Regulation
    from umsctl.ums import UMSForm

    p = plant(name)
    c = make_controller("backstepping", p, Regulation(np.zeros(2), p.names), c1=2.0, c2=5.0, lam=5.0,
                        method="abscissa")
    M = REFERENCES[name].M(np.zeros(2))
    g0 = -M[1, 0] / M[1, 1]
    K = float(c.gain_design.K[0, 0])
    assert abs(1.0 - K * g0) >= 0.5 and (1.0 - K * g0) < 0.0       # beyond 1/g0, as the tuned gains
    assert c.gain_design.margin == pytest.approx(abs(1.0 - K * g0), rel=1e-9)

    def field(x):
        tau, chi_dot = c.evaluate(0.0, x[:2], x[2:4], x[4:])
        return np.concatenate([x[2:4], p.forward_dynamics(x[:2], x[2:4], tau), chi_dot])

    J = np.column_stack([(field(1e-7 * e) - field(-1e-7 * e)) / 2e-7 for e in np.eye(5)])
    internal = np.linalg.eigvals(internal_dynamics(UMSForm(p), np.zeros(2), c.K, c.T))
    got = np.sort_complex(np.linalg.eigvals(J))
    np.testing.assert_allclose(got, np.sort_complex(np.concatenate([np.linalg.eigvals(c.z_dynamics()), internal])),
                               rtol=1e-5)
    assert np.max(got.real) < 0 and np.max(internal.real) == pytest.approx(c.gain_design.abscissa, rel=1e-9)


def test_design_gain_without_the_margin_lands_on_the_singular_gain():
    """Why the margin: on the cart-pole the unconstrained abscissa is smallest at K = 1/g0, where
    the fast internal eigenvalue goes to -infinity (measured 3e-7 from it, -8e7 1/s); the speed
    limit (SPEED_LIMIT times the shape dynamics' fastest open-loop |lambda|, 4.75 1/s) refuses it."""
    import re

    from umsctl.controllers.backstepping import design_gain
    from umsctl.exceptions import ParameterError
    from umsctl.ums import UMSForm

    M = REFERENCES["cartpole"].M(np.zeros(2))
    with pytest.raises(ParameterError, match="above 10 times the shape dynamics' fastest open-loop") as err:
        design_gain(UMSForm(plant("cartpole")), np.zeros(2), margin=0.0, T=1.0)
    K = float(re.search(r"at K = \[\[([-0-9.e+]+)\]\]", str(err.value)).group(1))
    fastest = float(re.search(r"eigenvalues up to ([0-9.e+]+) 1/s", str(err.value)).group(1))
    assert abs(1.0 + K * M[1, 0] / M[1, 1]) < 1e-3 and fastest > 1e6


@pytest.mark.parametrize("name, options, message", [
    ("cartpole", {"max_gain": 0.3}, "no K with [|]K_ij[|] <= 0.3 and T in [[]0.01, 10[]] s gives stable internal dynamics"),
    ("pendubot", {"margin": 1.0, "T": 1.0}, "T = 1 s gives stable internal dynamics with sigma_min[(]I - K b0[)] >= 1 "
     ".*: the best abscissa found is [+]"),  # with the shipped damping no K at T = 1 s
])
def test_design_gain_refuses_when_no_admissible_gain_exists(name, options, message):
    from umsctl.controllers.backstepping import design_gain
    from umsctl.exceptions import ParameterError
    from umsctl.ums import UMSForm

    with pytest.raises(ParameterError, match=message):
        design_gain(UMSForm(plant(name)), np.zeros(2), **options)


@pytest.mark.slow
def test_vertical_sflfjm_swingup_tracks_its_reference():
    """The first 0.3 s of the swing-up: q_r follows the closed-form quintic
    -pi + 2 pi (10 s^3 - 15 s^4 + 6 s^5), s = t / 2 s, and the whole state error stays below 1e-7."""
    from umsctl.simulation.runner import run_controller
    from umsctl.simulation.scenario import load_scenario

    scenario = load_scenario(SIMS / "sflfjm_vertical_swingup.toml")
    outcome = run_controller(scenario, scenario.controller("backstepping"), t_final=0.3)
    assert not outcome.result.diverged
    s = outcome.result.t / 2.0
    np.testing.assert_allclose(outcome.q[:, 0], -np.pi + 2 * np.pi * s ** 3 * (10 - 15 * s + 6 * s ** 2), atol=1e-7)
    assert outcome.q[-1, 0] + np.pi == pytest.approx(0.16721, abs=1e-5)
    assert np.max(np.abs(np.hstack([outcome.error, outcome.error_rate]))) < 1e-7

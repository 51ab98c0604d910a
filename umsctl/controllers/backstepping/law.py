r"""Block backstepping with integral action for Class-II UMSs (Eq. 5-23), general n and m.

Design coordinates are those of the plant the controller is built with (for the SFLFJM the
paper's :math:`\bar q = (q_r, \theta_L, \delta_1, \delta_2)`, a
:class:`~umsctl.plant.coordinates.TransformedPlant`); :meth:`BlockBackstepping.evaluate`
takes the coordinates of ``controller.plant`` (the base plant the simulator integrates) and
converts. With the partition :math:`q = (q_x, q_s)` of :class:`~umsctl.ums.form.UMSForm`
(n_x external, n_s shape variables), errors :math:`e_1 = q_s - q_{sd}`,
:math:`e_2 = \dot q_s - \dot q_{sd}`, :math:`e_3 = q_x - q_{xd}`,
:math:`e_4 = \dot q_x - \dot q_{xd}` (Eq. 7), :math:`u_d = \ddot q_{xd}`:

.. math::
   z_1 &= e_3 - K\big(e_1 + T(e_2 - g e_4)\big) && \text{(Eq. 9 with T = 1 s, reading R9)}\\
   \Omega &= e_2 + T\big(f + g u_d - \ddot q_{sd} - D(g) e_4\big) && \text{(Eq. 10, see readings R1, R9)}\\
   \dot\chi_1 &= z_1, \quad \alpha_1 = -c_1 z_1 - \lambda\chi_1 + K\Omega, \quad z_2 = e_4 - \alpha_1
        && \text{(Eq. 11-13)}\\
   u &= -(1 - c_1^2 + \lambda) z_1 - (c_1 + c_2) z_2 + \lambda c_1\chi_1 + u_d + K\dot\Omega
        && \text{(Eq. 20)}

and the torque from Eq. 2. On a plant that realises u (:math:`\ddot q_x = u`) the closed loop
obeys Eq. 21, :math:`\dot z_1 = z_2 - c_1 z_1 - \lambda\chi_1`, :math:`\dot z_2 = -z_1 - c_2 z_2`,
and :math:`V = \tfrac12\lambda\chi_1^T\chi_1 + \tfrac12 z_1^Tz_1 + \tfrac12 z_2^Tz_2` (Eq. 22)
decreases as :math:`\dot V = -c_1|z_1|^2 - c_2|z_2|^2`.

:math:`\dot\Omega` exactly (reading R2)
    Along the cascade (Eq. 3), :math:`\ddot q = A_0 + A_1 u` with :math:`A_0 = (0, f)`,
    :math:`A_1 = (I, g)`. With :math:`\dot M`, :math:`\ddot M` and the analytic
    :math:`\partial h/\partial q`, :math:`\partial h/\partial\dot q` from the plant's one dynamics
    interface (:meth:`Plant.dynamics <umsctl.plant.base.Plant.dynamics>`; :mod:`.terms` evaluates them):

    .. math::
       \dot f &= -m_{ss}^{-1}\big(h_{s,q}\dot q + h_{s,\dot q}\ddot q + \dot m_{ss} f\big),\qquad
       \frac{d}{dt}D(g) = -m_{ss}^{-1}\big(\ddot M_{s\cdot} A_1 + 2\dot m_{ss}D(g)\big),\\
       \dot\Omega &= \dot e_2 + \dot f + D(g)u_d + g\dot u_d - \dddot q_{sd}
                     - \tfrac{d}{dt}D(g)\,e_4 - D(g)(u - u_d) \;=\; a + b\,u,

    affine in u (u enters through :math:`\ddot q` in :math:`\dot e_2`, :math:`\dot f`,
    :math:`\dot e_4` and :math:`\ddot M`). Eq. 20 is then the linear equation
    :math:`(I - Kb)\,u = \mathrm{rhs} + Ka`, solved exactly (reading R3). This is Eq. 15-17
    by the chain rule, with every partial derivative from the analytic plant derivatives;
    only :math:`\partial^2 M/\partial q^2` along :math:`\dot q` can involve one central
    difference (rigid Pinocchio inertia that depends on q; exact zero for the SFLFJM).

Readings chosen where the paper is wrong or ambiguous
    R1. Eq. 10 drops a term: :math:`\frac{d}{dt}(g e_4) = D(g)e_4 + g(u - u_d)`, so
    :math:`\Omega` has :math:`+g u_d`; and :math:`\dot p_{sd}` is the reference's own
    :math:`\ddot q_{sd}`, not :math:`f_d + g_d u_d` (they agree when the reference satisfies
    Eq. 6). With this :math:`\Omega`, Eq. 14 holds for any C^3 reference. For regulation
    (:math:`u_d = 0`) or g = 0 it is the printed Eq. 10.
    R2. Eq. 15-17 omit the dependence of :math:`\Omega` on :math:`q_{xd}`, :math:`p_{xd}` and
    :math:`u_d(t)`, and mislabel two of the partial derivatives; :math:`\dot\Omega` is the
    full time derivative above, which needs the reference's jerk.
    R3. :math:`\dot\Omega` contains u, so Eq. 20 is implicit; it is solved as the affine
    equation it is, not with a previous u.
    R4. "p" in Eq. 3-8 is the velocity :math:`\dot q` (Eq. 3 says :math:`\dot q_s = p_s`), not the
    momentum of Eq. 40.
    R5. K is any n_x x n_s matrix (the paper asks for a positive diagonal :math:`K_{ij} = k`,
    i = j; that is the default). For the single-input SFLFJM a stabilising K needs a negative
    entry (see :func:`design_gain`).
    R6. Eq. 2 with a B that is not square (the paper's SFLFJM: :math:`B = [1; 0]` for
    :math:`q_x = (q_r, \theta_L)`) is a least-squares torque that does not realise u; such a
    partition is refused unless ``allow_unrealisable=True``.
    R7. The controller refuses a plant/partition that is not Class II or IIb
    (:func:`umsctl.ums.classify`); Assumption 3 is not required (the derivation does not use
    it; the Pendubot violates it).
    R9. Eq. 9 adds a position :math:`e_1` to a velocity :math:`e_2 - ge_4`, which assumes a time
    constant of 1 s (a unit-dependent choice). The law here takes the output
    :math:`y = e_1 + T(e_2 - ge_4)` with a time constant T > 0 in s (``T = 1`` is the paper's
    law exactly) and :math:`\Omega = \dot y`. From the terms of T = 1 (:mod:`.terms`):
    :math:`\Omega_T = T\Omega_1 + (1 - T)e_2`, :math:`a_T = Ta_1 + (1 - T)(f - \ddot q_{sd})`,
    :math:`b_T = Tb_1 + (1 - T)g` (since :math:`\dot e_2 = f + gu - \ddot q_{sd}`), exact for any
    reference. T is a second design parameter of the internal dynamics (:func:`internal_dynamics`):
    with one shape variable, K and KT are the two gains of a full state feedback on
    :math:`(e_1, e_2)`; on the damped Pendubot T = 1 leaves no stabilising K, T near 0.1 s does
    (docs/controllers-backstepping.md).
    R8. Theorem 2 (e -> 0) silently needs stable internal dynamics on the manifold
    :math:`\chi_1 = z_1 = z_2 = 0`; :func:`internal_dynamics` gives them (linearised) and
    :func:`design_gain` chooses K for them. The published SFLFJM configuration has none: its
    internal dynamics are unstable for every k in [-100, 100], even with two inputs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from umsctl.controllers.backstepping.terms import OmegaEvaluator, OmegaTerms, solve
from umsctl.controllers.base import Controller
from umsctl.controllers.gains import positive_gain
from umsctl.exceptions import ClassificationError, ParameterError
from umsctl.plant.base import Plant
from umsctl.plant.coordinates import TransformedPlant
from umsctl.trajectories.base import Reference
from umsctl.ums.classify import classify
from umsctl.ums.form import UMSForm

if TYPE_CHECKING:
    from umsctl.controllers.backstepping.design import GainDesign

def diagonal_gain(n_x: int, n_s: int, k: float) -> np.ndarray:
    """:math:`K_{ij} = k` for i = j, else 0, shape (n_x, n_s) (the paper's form of K)."""
    return k * np.eye(n_x, n_s)


@dataclass(frozen=True)
class BacksteppingTerms:
    """Every intermediate of one evaluation (design coordinates; shapes with n_x, n_s).

    Attributes
    ----------
    e1, e2 : (n_s,)
        Shape position and velocity errors.
    e3, e4 : (n_x,)
        External position and velocity errors.
    z1, z2, chi : (n_x,)
        Eq. 9, 13 and 11.
    omega : (n_s,)
        :math:`\\Omega`.
    a, b : (n_s,), (n_s, n_x)
        :math:`\\dot\\Omega = a + b u`.
    u : (n_x,)
        Eq. 20, the commanded :math:`\\ddot q_x`.
    omega_dot : (n_s,)
        a + b u.
    tau : (m,)
        Eq. 2 torque.
    V : float
        Eq. 22.
    """

    e1: np.ndarray
    e2: np.ndarray
    e3: np.ndarray
    e4: np.ndarray
    z1: np.ndarray
    z2: np.ndarray
    chi: np.ndarray
    omega: np.ndarray
    a: np.ndarray
    b: np.ndarray
    u: np.ndarray
    omega_dot: np.ndarray
    tau: np.ndarray
    V: float


class BlockBackstepping(Controller):
    """Block-backstepping tracking controller with integral action (Eq. 5-20).

    Parameters
    ----------
    plant : Plant
        The design plant. A :class:`TransformedPlant` (for example the paper's q_r coordinates,
        :func:`umsctl.paper.tip_coordinates`) is designed in its coordinates while
        ``controller.plant`` is its base, the plant the simulator integrates.
    reference : Reference
        Desired trajectory in the design coordinates.
    external : sequence of str or int, optional
        External variables :math:`q_x`; default the actuated coordinates.
    K : array_like, shape (n_x, n_s), optional
        Gain of Eq. 9; default :func:`diagonal_gain` with ``k``.
    k : float
        Diagonal gain used when K is not given (default 10).
    c1, c2, lam : float
        Positive gains of Eq. 12 and 19 (:math:`\\lambda` = ``lam``), 1/s or 1/s^2.
    T : float
        Time constant (s) of the output :math:`e_1 + T(e_2 - ge_4)` that K multiplies (reading
        R9); 1 is the paper's law.
    allow_unrealisable : bool
        Accept a partition whose u Eq. 2 cannot realise (rank B_x < n_x), as the paper's
        SFLFJM configuration; the torque is then Eq. 2's least-squares torque.
    name : str

    Attributes
    ----------
    design_plant : Plant
    form : UMSForm
    classification : Classification
    K : numpy.ndarray, shape (n_x, n_s)
    T : float
        The output's time constant, s.
    decoupled : bool
        :math:`m_{sx} \\equiv 0` for this partition (then g = D(g) = 0).
    gain_design : GainDesign or None
        How K was designed, if it was (set by the factories that design K).

    Raises
    ------
    ClassificationError
        The plant with this partition is not Class II/IIb, or u is not realisable and
        ``allow_unrealisable`` is False.
    ParameterError
        Non-positive gains, K of the wrong shape, a bad partition, a reference of the wrong
        size or coordinates, a singular m_ss at the reference's start.
    """

    gain_design: GainDesign | None = None
    #: Smallest |det(I - K b)| of Eq. 20 over the evaluations since the last reset (1 - K b when n_x = 1).
    loop_margin_seen: float = np.inf
    #: How the factory chose the gains (a JSON-ready dict, see :meth:`design`), if it did.
    design_record: dict | None = None

    def __init__(self, plant: Plant, reference: Reference, *, external: Sequence[str | int] | None = None,
                 K=None, k: float = 10.0, c1: float = 300.0, c2: float = 0.9, lam: float = 0.3,
                 T: float = 1.0, allow_unrealisable: bool = False, name: str = "backstepping"):
        self.name = name
        self.design_plant = plant
        if isinstance(plant, TransformedPlant):
            self.plant, self._T_inv = plant.base, plant.T_inv
        else:
            self.plant, self._T_inv = plant, None
        self.form = form = UMSForm(plant, external)
        self.classification = cls = classify(plant, external)
        if not cls.is_class_ii:
            raise ClassificationError(f"block backstepping needs a Class-II UMS (unactuated shape variables, "
                                      f"kinetic symmetry); {cls.summary()}")
        if not form.realisable and not allow_unrealisable:
            raise ClassificationError(f"u is not realisable: {form.n_x} external variables "
                                      f"({', '.join(form.external)}) but rank B_x = "
                                      f"{np.linalg.matrix_rank(form.B_x)}; Eq. 2 would give a least-squares "
                                      "torque (pass allow_unrealisable=True to accept that)")
        self.c1, self.c2, self.lam = positive_gain("c1", c1), positive_gain("c2", c2), positive_gain("lam", lam)
        self.T = positive_gain("T", T)
        nx, ns = form.n_x, form.n_s
        if K is None:
            kk = float(k)
            if not np.isfinite(kk):
                raise ParameterError(f"gain k must be finite, got {k!r}")
            K = diagonal_gain(nx, ns, kk)
        K = np.array(K, dtype=float)
        if K.ndim == 1 and nx == 1:
            K = K.reshape(1, -1)
        if K.shape != (nx, ns) or not np.all(np.isfinite(K)):
            raise ParameterError(f"K must be a finite {nx} x {ns} matrix (external {', '.join(form.external)}; "
                                 f"shape {', '.join(form.shape)}), got shape {K.shape}: {K.tolist()}")
        self.K = K
        self._KT = self.T * K
        if reference.n != plant.n or (reference.names is not None and tuple(reference.names) != plant.names):
            raise ParameterError(f"the reference must be in the design coordinates ({', '.join(plant.names)}), "
                                 f"got {reference.n} values ({', '.join(reference.names or ())})")
        self.reference = reference
        self.n_internal = nx
        self.nx = nx
        self._x, self._s = form.ix, form.is_
        self._k1 = -(1.0 - self.c1 ** 2 + self.lam)
        self._k2 = -(self.c1 + self.c2)
        self._k3 = self.lam * self.c1
        self._I = np.eye(nx)
        q0, v0, _, _ = reference.derivatives(0.0)
        form.drift(q0, v0)                                      # ParameterError if m_ss is singular
        self._terms = OmegaEvaluator(form)
        self.decoupled = self._terms.decoupled
        if self.decoupled:
            self._G = self._fold_linear_stage()

    def _linear_stage(self, q, v, qd, vd, ad, jd, xi, f, c):
        """(z1, z2, rhs + K a) when g = 0, from base (q, v), the reference, chi_1, f and c
        (:meth:`~umsctl.controllers.backstepping.terms.OmegaEvaluator.decoupled_parts`): linear in all."""
        x, s, K, T = self._x, self._s, self.K, self.T
        qb, vb = self._design_state(q, v)
        e, ev = qb - qd, vb - vd
        omega = ev[s] + T * (f - ad[s])
        a = f - ad[s] - T * (c + jd[s])
        z1 = e[x] - K @ (e[s] + T * ev[s])
        z2 = ev[x] + self.c1 * z1 + self.lam * xi - K @ omega
        rhs = self._k1 * z1 + self._k2 * z2 + self._k3 * xi + ad[x] + K @ a
        return np.concatenate([z1, z2, rhs])

    def _fold_linear_stage(self) -> np.ndarray:
        """G with (z1, z2, rhs + K a) = G (q, v, q_d, v_d, a_d, j_d, chi_1, f, c): one product per evaluation."""
        n, nx, ns = self.plant.n, self.nx, self.form.n_s
        sizes = [n] * 6 + [nx, ns, ns]
        cuts = np.cumsum(sizes)[:-1]
        return np.column_stack([self._linear_stage(*np.split(e, cuts)) for e in np.eye(sum(sizes))])

    # -- evaluation ------------------------------------------------------------------------
    def _design_state(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._T_inv is None:
            return q, v
        return self._T_inv @ q, self._T_inv @ v

    def _output_terms(self, terms: OmegaTerms, ev: np.ndarray, ad: np.ndarray) -> OmegaTerms:
        r"""The terms of the output :math:`e_1 + T(e_2 - ge_4)` from those of T = 1 (module doc, R9):
        :math:`\Omega_T = T\Omega + (1 - T)e_2`, :math:`a_T = Ta + (1 - T)(f - \ddot q_{sd})`,
        :math:`b_T = Tb + (1 - T)g`; the same terms when T = 1."""
        T = self.T
        if T == 1.0:
            return terms
        s = self._s
        return terms._replace(omega=T * terms.omega + (1.0 - T) * ev[s],
                              a=T * terms.a + (1.0 - T) * (terms.f - ad[s]), b=T * terms.b + (1.0 - T) * terms.g)

    def _core(self, t: float, q: np.ndarray, v: np.ndarray, xi: np.ndarray):
        qd, vd, ad, jd = self.reference.derivatives(t)
        qb, vb = self._design_state(q, v)
        e, ev = qb - qd, vb - vd
        terms = self._output_terms(self._terms(qb, vb, ev, ad, jd), ev, ad)
        x, s, K = self._x, self._s, self.K
        e4 = ev[x]
        z1 = e[x] - K @ (e[s] + self.T * (ev[s] - terms.g @ e4))
        z2 = e4 + self.c1 * z1 + self.lam * xi - K @ terms.omega
        rhs = self._k1 * z1 + self._k2 * z2 + self._k3 * xi + ad[x] + K @ terms.a
        lhs = self._I - K @ terms.b
        if self.nx == 1:
            u = rhs / lhs[0, 0]
        else:
            u = solve(lhs, rhs, "I - K b (Eq. 20 solved for u)")
        self._record(lhs)
        return e, ev, z1, z2, terms, u

    def _record(self, lhs: np.ndarray) -> None:
        """Keep the smallest :math:`|\\det(I - Kb)|` seen (one comparison when n_x = 1)."""
        d = abs(lhs[0, 0]) if self.nx == 1 else abs(float(np.linalg.det(lhs)))
        if d < self.loop_margin_seen:
            self.loop_margin_seen = d

    def reset_loop_margin(self) -> None:
        """Forget the smallest :math:`|\\det(I - Kb)|` seen (:attr:`loop_margin_seen` = inf)."""
        self.loop_margin_seen = np.inf

    def evaluate(self, t: float, q: np.ndarray, v: np.ndarray, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Torque (m,) in N m and :math:`\\dot\\chi_1 = z_1` (n_x,) at base coordinates (q, v).

        For a decoupled partition the terms linear in the errors are one product with the folded
        matrix of :meth:`_linear_stage`; otherwise :meth:`_core` (the same law, term by term).
        """
        if not self.decoupled:
            _, _, z1, _, terms, u = self._core(t, q, v, xi)
            return terms.alpha @ u + terms.beta, z1
        qd, vd, ad, jd = self.reference.derivatives(t)
        f, c, b, alpha, beta = self._terms.decoupled_parts(q, v)
        r = self._G @ np.concatenate((q, v, qd, vd, ad, jd, xi, f, c))
        nx = self.nx
        lhs = self._I - self._KT @ b
        self._record(lhs)
        rhs = r[2 * nx:]
        u = rhs / lhs[0, 0] if nx == 1 else solve(lhs, rhs, "I - K b (Eq. 20 solved for u)")
        return alpha @ u + beta, r[:nx]

    def diagnostics(self, t: float, q: np.ndarray, v: np.ndarray, xi: np.ndarray) -> BacksteppingTerms:
        """All intermediates of :meth:`evaluate` at base coordinates (q, v) and :math:`\\chi_1` = xi."""
        xi = np.array(xi, dtype=float)
        e, ev, z1, z2, terms, u = self._core(t, q, v, xi)
        x, s = self._x, self._s
        return BacksteppingTerms(e[s], ev[s], e[x], ev[x], z1, z2, xi, terms.omega, terms.a, terms.b, u,
                                 terms.a + terms.b @ u, terms.alpha @ u + terms.beta, self.lyapunov(z1, z2, xi))

    def omega(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:math:`\\Omega` (n_s,) at base coordinates (q, v); it does not depend on :math:`\\chi_1`."""
        qd, vd, ad, jd = self.reference.derivatives(t)
        qb, vb = self._design_state(q, v)
        ev = vb - vd
        return self._output_terms(self._terms(qb, vb, ev, ad, jd), ev, ad).omega

    def lyapunov(self, z1: np.ndarray, z2: np.ndarray, chi: np.ndarray) -> float:
        """Eq. 22, :math:`V = \\tfrac12\\lambda|\\chi_1|^2 + \\tfrac12|z_1|^2 + \\tfrac12|z_2|^2`."""
        return 0.5 * (self.lam * float(np.dot(chi, chi)) + float(np.dot(z1, z1)) + float(np.dot(z2, z2)))

    def design(self) -> dict:
        """The design as a JSON-ready dict: K, c1, c2 (1/s), lambda (1/s^2), the eigenvalues (1/s) of
        Eq. 21's z-dynamics and of the internal dynamics at the reference's start (None if that is
        not a rest point), |det(I - K g0)| and |det(I - K b0)| (b0 the b of Eq. 20 at rest, None
        off a rest point) there and the smallest |det(I - K b)| seen in the
        evaluations so far (None before any), plus the factory's record of how it chose them."""
        from umsctl.controllers.backstepping.design import internal_dynamics, rest_loop_gain
        from umsctl.controllers.spectra import complex_list

        q0 = self.reference.derivatives(0.0)[0]
        try:
            internal = complex_list(np.linalg.eigvals(internal_dynamics(self.form, q0, self.K, self.T)))
            rest_b = abs(float(np.linalg.det(np.eye(self.nx) - self.K @ rest_loop_gain(self.form, q0, self.T))))
        except (ParameterError, np.linalg.LinAlgError):
            internal = rest_b = None
        g0 = self.form.drift(q0, np.zeros(self.design_plant.n))[1]
        seen = self.loop_margin_seen
        return {"type": "block backstepping", "external": list(self.form.external), "shape": list(self.form.shape),
                "K": self.K.tolist(), "T": self.T, "c1": self.c1, "c2": self.c2, "lambda": self.lam,
                "z_eigenvalues": complex_list(np.linalg.eigvals(self.z_dynamics())),
                "internal_eigenvalues": internal,
                "abs_det_I_minus_K_g0": abs(float(np.linalg.det(np.eye(self.nx) - self.K @ g0))),
                "abs_det_I_minus_K_b0": rest_b,
                "min_abs_det_I_minus_K_b_seen": None if not np.isfinite(seen) else float(seen),
                **(self.design_record or {})}

    def z_dynamics(self) -> np.ndarray:
        """Matrix of Eq. 21 on :math:`(\\chi_1, z_1, z_2)`, shape (3 n_x, 3 n_x), 1/s."""
        I, Z = np.eye(self.nx), np.zeros((self.nx, self.nx))
        return np.block([[Z, I, Z], [-self.lam * I, -self.c1 * I, I], [Z, -I, -self.c2 * I]])
